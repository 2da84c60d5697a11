"""Grow options a method does not read: ``SeedGrower(method="growcut", relief_floor=0.3)`` (or
``seed_relief``, or ``geodesic``) grew exactly as without it, without a word; ``"auto"`` did not
hand ``relief_floor`` / ``seed_relief`` to its adaptive candidate (docs say they are adaptive's).
Now a method refuses an option it does not read, and auto passes them on."""

from __future__ import annotations

import numpy as np
import pytest
from tagcast.segmentation import SegmentationError
from tagcast.segmentation.grow import SeedGrower, grow_from_seeds

ADAPTIVE = {"relief_floor", "seed_relief", "connectivity", "relief_sigma"}
BANDS = {"relief_sigma", "texture_band", "intensity_band"}
#: what each method reads (SeedGrower's docstring): the rest must be refused
READS = {"adaptive": ADAPTIVE, "auto": ADAPTIVE, "vote": ADAPTIVE, "geodesic": BANDS,
         "blobs": BANDS, "growcut": set(), "sobel-watershed": set(),
         "adaptive-lone": ADAPTIVE - {"connectivity"}, "adaptive-selftrain": ADAPTIVE}
READS["adaptive-walk"] = ADAPTIVE   # handed to its adaptive grower
READS["adaptive-bgedge"] = ADAPTIVE - {"seed_relief"}   # it sets the start ridges itself
READS["adaptive-agree"] = ADAPTIVE   # handed to its adaptive-walk grower
READS["adaptive-fill"] = ADAPTIVE   # handed to its adaptive-walk grower
READS["adaptive-basin"] = ADAPTIVE   # handed to its adaptive-walk growers

GIVEN = {"relief_floor": 0.3, "seed_relief": "voxel", "connectivity": 6, "relief_sigma": 1.0,
         "texture_band": 4.0, "intensity_band": 5.0}


@pytest.mark.parametrize("method", sorted(READS))
@pytest.mark.parametrize("option", sorted(GIVEN))
def test_an_option_the_method_does_not_read_is_refused(method, option):
    img = np.random.default_rng(0).normal(100, 10, (12, 12, 6)).astype(np.float32)
    if option in READS[method]:
        assert SeedGrower(img, method=method, **{option: GIVEN[option]}).method == method
        return
    with pytest.raises(SegmentationError) as err:
        SeedGrower(img, method=method, **{option: GIVEN[option]})
    line = str(err.value)
    assert line.startswith(f"{option} is not an option of the {method!r} grow method")
    assert "leave it out" in line and "\n" not in line


def test_growcut_and_geodesic_name_what_reads_relief_floor():
    img = np.zeros((8, 8, 8), np.float32)
    img[4:] = 50
    for method in ("growcut", "geodesic"):
        with pytest.raises(SegmentationError, match=r"relief_floor is read by adaptive, auto, vote"):
            SeedGrower(img, method=method, relief_floor=0.3)
        with pytest.raises(SegmentationError, match=r"seed_relief is read by adaptive, auto, vote"):
            SeedGrower(img, method=method, seed_relief="stroke")


def _thick_slices():
    """A lesion on 5 mm slices of 1 mm pixels: relief_floor changes adaptive's grow here."""
    rng = np.random.default_rng(3)
    z, y, x = np.meshgrid(np.arange(12), np.arange(40), np.arange(40), indexing="ij")
    img = 40.0 + rng.normal(0, 6, z.shape)
    ball = ((x - 20) ** 2 + (y - 20) ** 2) / 100 + (z - 6) ** 2 / 9 < 1
    img[ball] += 30
    img = np.transpose(img, (2, 1, 0)).astype(np.float32)      # (x, y, z): z the thick axis
    seeds = np.zeros(img.shape, np.int16)
    seeds[20, 20, 6] = 1
    seeds[2:38:6, 2, 1:11:3] = 9
    seeds[2, 2:38:6, 1:11:3] = 9
    return img, seeds


def test_auto_hands_relief_floor_and_seed_relief_to_its_adaptive_candidate():
    img, seeds = _thick_slices()
    spacing = (1.0, 1.0, 5.0)
    for option, value in (("relief_floor", 0.5), ("seed_relief", "voxel")):
        auto = SeedGrower(img, spacing=spacing, method="auto", **{option: value})
        adaptive = auto._body.growers["adaptive"]
        assert getattr(adaptive, option) == (float(value) if option == "relief_floor" else value)
        assert auto._body.growers["sobel-watershed"].method == "sobel-watershed"
        grown = auto.grow(seeds, background=9)
        assert auto._body.last_choice == "adaptive"
        want = grow_from_seeds(img, seeds, background=9, spacing=spacing, **{option: value})
        assert (want != grow_from_seeds(img, seeds, background=9, spacing=spacing)).sum() > 20
        np.testing.assert_array_equal(grown, want)     # adaptive's grow with the option


def test_every_method_is_in_the_table_above():
    from tagcast.segmentation.grow_methods import METHODS

    assert set(READS) == set(METHODS)          # a new method: say what it reads, here and there
