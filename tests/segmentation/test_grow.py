"""Grow from seeds as pure functions on arrays: objects, background, kept labels, mask, re-grow."""

import numpy as np
import pytest
from tagcast.segmentation import (
    GROW_DEFAULT_METHOD,
    GROW_METHODS,
    Cancelled,
    SeedGrower,
    SegmentationError,
    grow_from_seeds,
)


def _two_halves(ndim, n=24):
    shape = (n, n) if ndim == 2 else (8, n, n)
    img = np.zeros(shape, np.float32)
    img[..., n // 2:] = 100.0
    img += np.random.default_rng(0).normal(0, 2, shape).astype(np.float32)
    seeds = np.zeros(shape, np.int16)
    seeds[..., 3, 3] = 7
    seeds[..., 3, n - 4] = 2
    return img, seeds


def test_methods_are_listed():
    assert GROW_DEFAULT_METHOD in GROW_METHODS and "growcut" in GROW_METHODS


@pytest.mark.parametrize("ndim", [2, 3])
@pytest.mark.parametrize("method", GROW_METHODS)
def test_each_seed_value_grows_its_half(ndim, method):
    img, seeds = _two_halves(ndim)
    out = grow_from_seeds(img, seeds, method=method)
    assert out.shape == img.shape and out.dtype == seeds.dtype
    n = img.shape[-1]
    assert np.mean(out[..., : n // 2] == 7) > 0.97
    assert np.mean(out[..., n // 2:] == 2) > 0.97


def test_background_value_becomes_zero():
    img, seeds = _two_halves(3)
    out = grow_from_seeds(img, seeds, background=2)
    n = img.shape[-1]
    assert set(np.unique(out).tolist()) == {0, 7}
    assert np.all(out[..., n // 2 + 1:] == 0)


def test_existing_labels_outside_seeded_objects_are_kept():
    img, seeds = _two_halves(3)
    labels = np.zeros(img.shape, np.uint16)
    labels[:, 10:14, 0:6] = 40     # another object, not seeded: kept and not grown into
    labels[:, 20:, 0:4] = 7        # an old extent of a seeded object: re-grown
    out = grow_from_seeds(img, seeds, background=2, labels=labels)
    assert np.all(out[labels == 40] == 40)
    assert np.all(out[:, 20:, 0:4] == 7)  # the left half still belongs to 7 by the grow
    assert out.dtype == np.result_type(seeds.dtype, labels.dtype)


def test_mask_restricts_growth():
    img, seeds = _two_halves(3)
    mask = np.zeros(img.shape, bool)
    mask[:, :12, :] = True
    out = grow_from_seeds(img, seeds, mask=mask)
    assert np.all(out[~mask] == 0) and np.all(out[mask] > 0)


def test_texture_separates_touching_objects_of_equal_mean():
    rng = np.random.default_rng(1)
    img = np.full((12, 40, 40), 100.0, np.float32)
    img[:, :, 20:] += rng.normal(0, 30, (12, 40, 20)).astype(np.float32)
    img += rng.normal(0, 2, img.shape).astype(np.float32)
    seeds = np.zeros(img.shape, np.int32)
    seeds[6, 19:22, 4:7] = 1
    seeds[6, 19:22, 33:36] = 2
    # the geodesic's texture band; "adaptive" (the default) weighs texture only softly and,
    # from these two 3×3 strokes alone, gives the textured side 0.71 (26 neighbours; docs/grow.md)
    out = grow_from_seeds(img, seeds, method="geodesic")
    assert np.mean(out[:, :, :18] == 1) > 0.9 and np.mean(out[:, :, 22:] == 2) > 0.9


def test_regrow_after_added_stroke_is_incremental_and_equals_a_fresh_grow():
    img, seeds = _two_halves(3, n=32)
    img[:, 20:24, 4:12] = 100.0  # a bright island inside the dark half
    grower = SeedGrower(img)
    first = grower.grow(seeds, background=2)
    more = seeds.copy()
    more[4, 21:23, 6:8] = 5       # a new object would refit: use an existing value instead
    more[4, 21:23, 6:8] = 7
    again = grower.grow(more, background=2)
    assert grower.last_was_incremental
    fresh = grow_from_seeds(img, more, background=2)
    np.testing.assert_array_equal(again, fresh)
    assert first.shape == again.shape


def test_erased_seed_triggers_a_full_grow():
    img, seeds = _two_halves(3)
    grower = SeedGrower(img)
    grower.grow(seeds)
    fewer = seeds.copy()
    fewer[0, 3, 3] = 0
    grower.grow(fewer)
    assert not grower.last_was_incremental


def test_progress_and_cancel():
    img, seeds = _two_halves(3)
    seen = []
    grow_from_seeds(img, seeds, progress=seen.append)
    assert seen[-1] == 1.0 and all(0 <= f <= 1 for f in seen)
    assert seen == sorted(seen)
    with pytest.raises(Cancelled):
        grow_from_seeds(img, seeds, cancel=lambda: True)


def test_cancelled_grow_is_not_continued():
    img, seeds = _two_halves(3)
    grower = SeedGrower(img)
    with pytest.raises(Cancelled):
        grower.grow(seeds, cancel=lambda: True)
    out = grower.grow(seeds)
    np.testing.assert_array_equal(out, grow_from_seeds(img, seeds))


@pytest.mark.parametrize("make, message", [
    (lambda img, s: {"seeds": s[:, :5]}, "differs from the image shape"),
    (lambda img, s: {"seeds": np.zeros_like(s)}, "seeds are empty"),
    (lambda img, s: {"seeds": np.where(s == 2, 2, 0), "background": 2}, "only the background"),
    (lambda img, s: {"seeds": s, "background": 9}, "background value 9 is not among"),
    (lambda img, s: {"seeds": s.astype(float)}, "integer label values"),
    (lambda img, s: {"seeds": s, "mask": np.zeros(img.shape, bool)}, "mask has no voxels"),
    (lambda img, s: {"seeds": s, "labels": np.zeros((2, 2))}, "labels shape"),
    (lambda img, s: {"seeds": s, "method": "magic"}, "unknown grow method"),
    (lambda img, s: {"seeds": s, "spacing": (1, 0, 1)}, "spacing"),
])
def test_bad_input_is_one_clean_line(make, message):
    img, seeds = _two_halves(3)
    kw = make(img, seeds)
    with pytest.raises(SegmentationError, match=message) as err:
        grow_from_seeds(img, kw.pop("seeds"), **kw)
    assert "\n" not in str(err.value)


def test_nan_image_is_refused():
    img, seeds = _two_halves(2)
    img[0, 0] = np.nan
    with pytest.raises(SegmentationError, match="NaN"):
        grow_from_seeds(img, seeds)


def test_docstring_examples():
    import doctest

    from tagcast.segmentation import grow

    result = doctest.testmod(grow, extraglobs={"np": np})
    assert result.attempted > 0 and result.failed == 0


@pytest.mark.slow  # a benchmark script: CI's lower-bound step runs the fast tests only
def test_grow_bench_quick_prints_its_tables(tmp_path):
    import json
    import subprocess
    import sys
    from pathlib import Path

    repo = Path(__file__).resolve().parents[2]
    out = subprocess.run([sys.executable, str(repo / "benchmarks" / "grow_bench.py"), "--quick",
                          "--no-random-walker", "--json", str(tmp_path / "g.json")],
                         capture_output=True, text=True, timeout=300, cwd=repo, check=False)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "| 3D nuclei | geodesic |" in out.stdout and "| 48³ |" in out.stdout
    figures = json.loads((tmp_path / "g.json").read_text())
    methods = {r["method"] for r in figures["quality"]}
    assert methods == {"adaptive", "geodesic", "growcut", "blobs", "watershed"}
    assert figures["timing"]["regrow_incremental"] is True


def test_overwrite_grows_over_other_objects():
    img, seeds = _two_halves(3)
    labels = np.zeros(img.shape, np.uint16)
    labels[:, 10:14, 0:6] = 40
    out = grow_from_seeds(img, seeds, background=2, labels=labels, overwrite=True)
    assert not np.any(out == 40) and np.all(out[labels == 40] == 7)


def test_slabwise_filters_equal_the_whole_volume_and_check_between_slabs(monkeypatch):
    from scipy import ndimage as ndi
    from tagcast.segmentation import grow_features
    from tagcast.segmentation.grow_features import slabwise

    monkeypatch.setattr(grow_features, "_SLAB_VOXELS", 0)   # slabs of 32 slices however small
    img = np.random.default_rng(2).normal(0, 1, (100, 12, 10)).astype(np.float32)
    calls = []
    got = slabwise(lambda a: ndi.gaussian_gradient_magnitude(a, 0.7), img, 0.7,
                   check=lambda: calls.append(1))
    np.testing.assert_allclose(got, ndi.gaussian_gradient_magnitude(img, 0.7), atol=1e-6)
    assert len(calls) == 4  # 100 slices in slabs of 32


def test_cancel_during_the_features_of_a_big_volume(monkeypatch):
    from tagcast.segmentation import grow_features

    monkeypatch.setattr(grow_features, "_SLAB_VOXELS", 0)   # as a big volume: slabs of 32
    img = np.random.default_rng(3).normal(0, 1, (96, 16, 16)).astype(np.float32)
    seeds = np.zeros(img.shape, np.int8)
    seeds[5, 5, 5] = 1
    asked = []

    def cancel():
        asked.append(1)
        return len(asked) > 3  # after a few slabs

    with pytest.raises(Cancelled):
        grow_from_seeds(img, seeds, cancel=cancel)
    assert len(asked) == 4


def test_progress_is_monotone_when_rims_are_filled():
    img, seeds = _two_halves(2)  # the edge between the halves is outside both texture bands
    seen = []
    out = grow_from_seeds(img, seeds, progress=seen.append)
    assert np.all(out > 0)
    assert seen == sorted(seen) and seen[-1] == 1.0


def test_relief_at_several_scales_and_a_bad_scale():
    img, seeds = _two_halves(3)
    out = grow_from_seeds(img, seeds, relief_sigma=(0.5, 1.0), method="geodesic")
    assert np.mean(out[..., :12] == 7) > 0.97 and np.mean(out[..., 12:] == 2) > 0.97
    with pytest.raises(SegmentationError, match="relief_sigma must be positive"):
        grow_from_seeds(img, seeds, relief_sigma=(0.5, 0.0))
    # the default (adaptive) floods one scale's relief: it used the first and dropped the rest
    with pytest.raises(SegmentationError, match="takes one relief_sigma"):
        grow_from_seeds(img, seeds, relief_sigma=(0.5, 1.0))



def test_blobs_separates_touching_nuclei_better_than_the_default():
    """The grow bench's instance-nuclei volume at 40³ (touching bright blobs, noise 12): the
    valley walls of 'blobs' split them where the gradient flood lets one nucleus take its
    neighbour's half (measured 0.90 vs 0.77 mean Dice), and the valley depth is what marks
    the dim saddles between them."""
    from scipy import ndimage as ndi

    from benchmarks import grow_cases as gc
    from tagcast.segmentation.grow_features import valley_depth

    img, truth, _, _ = gc.nuclei_case(n=40)
    seeds = gc.draw_seeds(truth)

    def mean_dice(method):
        out = grow_from_seeds(img, seeds, background=gc.BACKGROUND, method=method)
        return np.mean([2 * np.sum((out == i) & (truth == i))
                        / (np.sum(out == i) + np.sum(truth == i))
                        for i in np.unique(truth[truth > 0])])

    assert mean_dice("blobs") > mean_dice("geodesic") + 0.08
    # the valley depth: high where two nuclei touch, zero in their cores
    depth = valley_depth(img, spacing=(1, 1, 1))
    between = np.zeros(truth.shape, bool)
    for axis in range(3):
        a, b = np.swapaxes(truth, 0, axis), np.swapaxes(between, 0, axis)
        touch = (a[1:] > 0) & (a[:-1] > 0) & (a[1:] != a[:-1])
        b[1:] |= touch
        b[:-1] |= touch
    core = ndi.binary_erosion(truth > 0, iterations=2) & ~ndi.binary_dilation(between, iterations=2)
    assert between.sum() > 100 and core.sum() > 100
    assert depth[between].mean() > 1.0 and depth[core].mean() < 0.1
