"""SeedGrower(relief_floor=): the adaptive relief's σ floored per axis (thick slices).

On 5 mm slices of 1 mm pixels the spacing-aware σ along the slices is 0.12 voxel, where a
Gaussian derivative is 0 to float precision: the flood's relief has no edge across slices.  The
option gives it one there, and leaves every axis whose σ is already at or above the floor (all
axes of an isotropic volume) exactly as it was.
"""

import numpy as np
import pytest

from tagcast.segmentation import SeedGrower
from tagcast.segmentation.errors import SegmentationError
from tagcast.segmentation.grow import relief_sigmas


def _thick_block():
    """A bright disc on slices 2–4 of 7 slices 5 mm thick (1 mm pixels), noise 5."""
    rng = np.random.default_rng(0)
    img = rng.normal(0, 5, (40, 40, 7)).astype(np.float32)
    yy, xx = np.mgrid[:40, :40]
    disc = (yy - 20) ** 2 + (xx - 20) ** 2 <= 8 ** 2
    for z in (2, 3, 4):
        img[:, :, z][disc] += 60
    seeds = np.zeros(img.shape, np.uint8)
    seeds[19:22, 19:22, 3] = 1
    seeds[:4, :4, :] = 2
    return img, seeds


def _relief_at(grower, index, shape):
    # the relief the front reads (noise steps), column 1 of the grower's per-voxel pairs
    return float(grower._ir[np.ravel_multi_index(index, shape), 1])


def test_the_floor_raises_only_the_sigmas_below_it():
    assert relief_sigmas((0.6, 0.6, 0.12), 0.3) == (0.6, 0.6, 0.3)
    assert relief_sigmas((0.6, 0.6, 0.6), 0.3) == (0.6, 0.6, 0.6)
    assert relief_sigmas((0.6, 0.6, 0.12), None) == (0.6, 0.6, 0.12)


def test_thick_slices_get_an_edge_across_them():
    img, seeds = _thick_block()
    above = (20, 20, 1)        # in-plane flat (the disc's centre), the block's face one slice down
    relief = {}
    for floor in (None, 0.3, 0.5):
        grower = SeedGrower(img, spacing=(1, 1, 5), relief_floor=floor, method="adaptive")
        grower.grow(seeds, background=2)
        relief[floor] = _relief_at(grower, above, img.shape)
    # without a floor the face is invisible there: what is left is the in-plane noise's gradient
    assert relief[0.3] > relief[None]
    assert relief[0.5] > 4 * relief[None]


@pytest.mark.parametrize("spacing", [(1.0, 1.0, 1.0), (2.0, 2.0, 2.0), (1.0, 1.0, 1.2)])
def test_volumes_with_no_axis_below_the_floor_grow_exactly_as_without_it(spacing):
    rng = np.random.default_rng(3)
    img = rng.normal(0, 5, (24, 24, 24)).astype(np.float32)
    img[6:14, 6:14, 6:14] += 40
    img[12:20, 12:20, 10:20] += 20
    truth_a = np.zeros(img.shape, bool)
    truth_a[6:14, 6:14, 6:14] = True
    seeds = np.zeros(img.shape, np.uint8)
    seeds[9:11, 9:11, 9:11] = 1
    seeds[15:17, 15:17, 14:16] = 2
    seeds[0:2, 0:2, :] = 3
    plain = SeedGrower(img, spacing=spacing, method="adaptive")
    floored = SeedGrower(img, spacing=spacing, relief_floor=0.3)
    for step in range(2):          # a first grow and an incremental re-grow after a stroke
        a = plain.grow(seeds, background=3)
        b = floored.grow(seeds, background=3)
        assert np.count_nonzero(a != b) == 0
        seeds[12:14, 12:14, 12] = 2   # a correction stroke for object 2
    assert floored.last_was_incremental


@pytest.mark.parametrize("bad", [0, -1.0, float("nan"), float("inf"), "x"])
def test_a_floor_that_is_not_a_positive_number_is_refused(bad):
    with pytest.raises(SegmentationError, match="relief_floor must be a positive number"):
        SeedGrower(np.zeros((8, 8, 8)), relief_floor=bad)


def test_the_benchmark_runs_the_candidate_by_name():
    from benchmarks import interactive_bench as ib

    factories = ib.method_factories(["adaptive", "adaptive:zrelief"])
    assert list(factories) == ["adaptive", "adaptive:zrelief"]
    img, seeds = _thick_block()
    seeds = np.where(seeds == 2, ib.BG, seeds).astype(np.int32)   # the benchmark's background
    out = factories["adaptive:zrelief"](img, (1.0, 1.0, 5.0))(seeds)
    assert out[20, 20, 3] == 1 and out[0, 0, 0] == 0
