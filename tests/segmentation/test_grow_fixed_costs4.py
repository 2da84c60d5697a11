"""Fixed costs of a first grow, fourth pass (docs/grow.md "Fixed costs, fourth pass"): a
volume of ≤ 4 M voxels filtered in one slab, and the image's finite check run once.  Counted
(filter calls, cancel checks, ``np.isfinite`` passes) and compared voxel for voxel; no clock."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage as ndi
from tagcast.segmentation import SeedGrower
from tagcast.segmentation import grow as grow_module
from tagcast.segmentation import grow_features as gf


def _count_slabs(shape, monkeypatch=None):
    image = np.broadcast_to(np.zeros((1, 1, 1), np.float32), shape)   # no memory behind it
    calls, checks = [], []

    def fn(a):
        calls.append(a.shape[0])
        return np.zeros(a.shape, np.uint8)

    gf.slabwise(fn, image, 0.6, check=lambda: checks.append(1), out_dtype=np.uint8)
    return len(calls), len(checks)


def test_a_small_crop_is_filtered_in_one_call():
    # brain2 MR lesion's grid: 91 slices of 95 × 7 were three slabs of 32 slices
    assert gf.slab_slices((91, 95, 7)) == 91
    assert _count_slabs((91, 95, 7)) == (1, 0)


def test_big_volumes_keep_slabs_of_32_slices():
    assert gf.slab_slices((100, 512, 512)) == 32          # 26 M voxels, as before
    assert gf.slab_slices((256, 256, 256)) == 32          # the timing volume: 8 slabs, as before
    assert gf.slab_slices((64, 256, 256)) == 64           # 4 M voxels: one slab
    assert _count_slabs((1100, 64, 128)) == (35, 35)       # 9 M voxels: 35 slabs, a check each


def test_slabbed_features_equal_one_pass(monkeypatch):
    """The slabs (forced small) and the one pass give the same features, bit for bit."""
    rng = np.random.default_rng(4)
    img = (rng.normal(size=(91, 20, 7)) * 30 + 100).astype(np.float32)
    sig = (0.6, 0.6, 0.6)
    whole = gf.slabwise(lambda a: gf.smooth_and_gradient(a, sig), img, sig[0],
                        check=lambda: None, n_out=2)
    monkeypatch.setattr(gf, "_SLAB_VOXELS", 0)
    assert gf.slab_slices(img.shape) == 32
    slabs = gf.slabwise(lambda a: gf.smooth_and_gradient(a, sig), img, sig[0],
                        check=lambda: None, n_out=2)
    for w, s, ref in zip(whole, slabs, (ndi.gaussian_filter(img, sig),
                                        ndi.gaussian_gradient_magnitude(img, sig))):
        assert np.array_equal(w, s) and np.array_equal(w, ref)
    seeds = np.zeros(img.shape, np.uint8)
    seeds[10, 5, 3], seeds[70, 15, 3] = 1, 2
    got = []
    for voxels in (0, 1 << 22):
        monkeypatch.setattr(gf, "_SLAB_VOXELS", voxels)
        grower = SeedGrower(img, method="adaptive")     # its features
        got.append((grower.grow(seeds, cancel=lambda: False), grower._ir.copy(),
                     grower._bins.copy()))
    for a, b in zip(*got):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("dtype,passes", [(np.float32, 1), (np.float64, 2), (np.float16, 1),
                                          (np.int16, 0), (np.uint8, 0), (bool, 0)])
def test_the_finite_check_runs_once_where_it_can_fail(monkeypatch, dtype, passes):
    real, seen = np.isfinite, []

    def counting(a, *args, **kwargs):
        seen.append(a.dtype)
        return real(a, *args, **kwargs)

    monkeypatch.setattr(grow_module.np, "isfinite", counting)
    out = grow_module._validate_image(np.ones((4, 5, 6), dtype))
    assert out.dtype == np.float32 and len(seen) == passes


def test_what_the_finite_check_refuses_is_still_refused():
    for bad, why in ((np.array([[np.nan, 1.0]], np.float32), "NaN or infinite"),
                     (np.array([[np.inf, 1.0]], np.float16), "NaN or infinite"),
                     (np.array([[1e300, 1.0]]), "beyond the float32 range")):
        with pytest.raises(grow_module.SegmentationError, match=why):
            grow_module._validate_image(bad)
