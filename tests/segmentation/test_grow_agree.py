"""``"adaptive-agree"`` (segmentation/grow_agree.py): the default grow, a lone object cut to the
voxels the Sobel watershed gives it too where the two agree; ``"adaptive-walk"`` elsewhere."""

from __future__ import annotations

import numpy as np
import pytest
import tagcast
from tagcast.segmentation import grow_agree
from tagcast.segmentation.grow import SeedGrower

BG = 9


def _lesion(seed=0, leak=True):
    """A bright sphere on 1 × 1 × 3 mm voxels; with ``leak`` a dim slab touches it across a slice
    face (the flood's relief has no edge across thick slices; the Sobel one has)."""
    rng = np.random.default_rng(seed)
    z, y, x = np.mgrid[:28, :28, :10]
    truth = ((z - 14) ** 2 + (y - 14) ** 2 + ((x - 4) * 3) ** 2 < 64).astype(np.int32)
    img = rng.normal(0.0, 4.0, truth.shape).astype(np.float32)
    img[truth == 1] += 60.0
    if leak:
        img[8:20, 8:20, 7:9] += 45.0 * (truth[8:20, 8:20, 7:9] == 0)
    seeds = np.zeros(truth.shape, np.int32)
    seeds[13:16, 13:16, 4] = 1
    for k in range(0, 28, 6):
        seeds[k, 0, ::3] = BG
        seeds[0, k, ::3] = BG
        seeds[27, k, ::3] = BG
    return img, truth, seeds


def _dice(pred, truth):
    p, t = pred == 1, truth == 1
    return 2.0 * np.count_nonzero(p & t) / (p.sum() + t.sum())


def test_cut_keeps_the_voxels_both_give_and_the_seeds():
    walked = np.array([1, 1, 1, 1, 0, 0])
    shed = np.array([1, 1, 1, 0, 0, 1])
    seeds = np.array([0, 0, 0, 0, 0, 0])
    assert grow_agree.cut_to_agreement(walked, shed, seeds, 1).tolist() == [1, 1, 1, 0, 0, 0]
    seeds[3] = 1                                         # a seed the watershed lost stays
    assert grow_agree.cut_to_agreement(walked, shed, seeds, 1).tolist() == [1, 1, 1, 1, 0, 0]


def test_disagreeing_grows_leave_the_default_standing():
    walked = np.array([1, 1, 1, 1, 0, 0])
    shed = np.array([1, 0, 0, 0, 0, 0])                  # Dice 0.4 < 0.5
    out = grow_agree.cut_to_agreement(walked, shed, np.zeros(6, int), 1)
    assert out is walked
    assert grow_agree.cut_to_agreement(walked, shed, np.zeros(6, int), 1, agree=0.3).tolist() \
        == [1, 0, 0, 0, 0, 0]


def test_a_lone_lesion_is_cut_and_seeds_never_change_label():
    img, truth, seeds = _lesion()
    spacing = (1.0, 1.0, 3.0)
    walk = SeedGrower(img, spacing=spacing, method="adaptive-walk").grow(seeds, background=BG)
    shed = SeedGrower(img, spacing=spacing, method="sobel-watershed").grow(seeds, background=BG)
    g = SeedGrower(img, spacing=spacing, method="adaptive-agree")
    out = g.grow(seeds, background=BG)
    body = g._body
    assert body.last_agreement is not None and body.last_agreement >= grow_agree.AGREE
    assert set(np.unique(out)) <= {0, 1}
    assert np.all(out[seeds == 1] == 1) and np.all(out[seeds == BG] == 0)
    # the voxels both give the object, and its seeds: the slab the default leaked into is cut
    assert np.array_equal(out == 1, ((walk == 1) & (shed == 1)) | (seeds == 1))
    leaked = (walk == 1) & (truth == 0)
    assert np.count_nonzero(leaked & (out == 1)) < np.count_nonzero(leaked)


def test_correction_rounds_never_lower_the_dice_on_a_lesion():
    img, truth, seeds = _lesion(seed=1)
    g = SeedGrower(img, spacing=(1.0, 1.0, 3.0), method="adaptive-agree")
    out = g.grow(seeds, background=BG)
    dice = [_dice(out, truth)]
    for _ in range(3):   # one disc on the largest error, valued with the truth there
        err = (out == 1) != (truth == 1)
        if not err.any():
            break
        z, y, x = np.argwhere(err)[len(np.argwhere(err)) // 2]
        want = 1 if truth[z, y, x] else BG
        seeds[max(z - 1, 0):z + 2, max(y - 1, 0):y + 2, x] = np.where(
            truth[max(z - 1, 0):z + 2, max(y - 1, 0):y + 2, x] == (want == 1), want,
            seeds[max(z - 1, 0):z + 2, max(y - 1, 0):y + 2, x])
        out = g.grow(seeds, background=BG)
        assert np.all(out[seeds == 1] == 1) and np.all(out[seeds == BG] == 0)
        dice.append(_dice(out, truth))
    assert all(b >= a - 1e-9 for a, b in zip(dice, dice[1:])), dice


def test_several_objects_are_the_default_voxel_for_voxel():
    img, truth, seeds = _lesion(leak=False)
    seeds[2:4, 20:22, 4] = 2
    seeds[20:22, 2:4, 4] = 3
    a = SeedGrower(img, method="adaptive-walk").grow(seeds, background=BG)
    g = SeedGrower(img, method="adaptive-agree")
    assert np.array_equal(g.grow(seeds, background=BG), a)
    assert g._body.last_agreement is None                # the watershed did not grow


def test_a_continued_front_then_a_reset_is_a_fresh_grow():
    img, truth, seeds = _lesion(seed=2)
    g = SeedGrower(img, spacing=(1.0, 1.0, 3.0), method="adaptive-agree")
    g.grow(seeds, background=BG)
    seeds[10:12, 14, 3] = 1                              # an added stroke: a continued front
    continued = g.grow(seeds, background=BG)
    assert g.last_was_incremental
    fresh = SeedGrower(img, spacing=(1.0, 1.0, 3.0), method="adaptive-agree")
    want = fresh.grow(seeds, background=BG)
    g.reset_front()
    assert np.array_equal(g.grow(seeds, background=BG), want)
    assert np.all(continued[seeds == 1] == 1)


@pytest.mark.parametrize("method", ["adaptive-agree"])
def test_the_api_grows_with_it(method):
    img, truth, seeds = _lesion(seed=3)
    out = tagcast.grow(img, seeds, background=BG, method=method, spacing=(1.0, 1.0, 3.0))
    assert np.all(out[seeds == 1] == 1)
    assert _dice(out, truth) > 0.5
