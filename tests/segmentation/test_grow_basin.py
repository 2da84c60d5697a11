"""``"adaptive-basin"`` (segmentation/grow_basin.py): ``"adaptive-agree"``, and a background
stroke takes a lone object's voxels only where the Sobel watershed's background takes them too;
``"adaptive-walk"`` elsewhere."""

from __future__ import annotations

import numpy as np
import pytest
import tagcast
from scipy import ndimage as ndi
from tagcast.segmentation import grow_agree, grow_basin
from tagcast.segmentation.grow import SeedGrower

from tests.segmentation.test_grow_agree import BG, _dice, _lesion

SPACING = (1.0, 1.0, 3.0)


def test_background_strokes_leave_the_dots_out():
    seeds = np.zeros((6, 4, 3), np.int32)
    seeds[0, 0, 0] = BG                    # a dot
    seeds[3:5, 1, 1] = BG                  # a two-voxel stroke
    seeds[5, 2, 2] = BG                    # touches the stroke diagonally (26-connected)
    seeds[2, 2, 2] = 1                     # an object seed is never a background stroke
    got = grow_basin.background_strokes(seeds, BG)
    assert np.argwhere(got).tolist() == [[3, 1, 1], [4, 1, 1], [5, 2, 2]]
    assert not got[0, 0, 0] and not got[2, 2, 2]
    assert not grow_basin.background_strokes(np.zeros((3, 3, 3), int), BG).any()


def test_the_object_is_the_union_of_both_walks_cut_to_the_watershed():
    walked = np.array([1, 1, 0, 0, 0, 2, 1])
    bare = np.array([1, 1, 1, 1, 0, 2, 0])   # the object without the background strokes
    shed = np.array([1, 0, 1, 0, 1, 2, 0])
    seeds = np.array([0, 0, 0, 0, 0, 0, 1])
    out = grow_basin.bounded_object(walked, bare, shed, seeds, 1)
    # voxel 1: only the walks give it -> cut; 2: the strokes took it, the watershed did not ->
    # back; 3: the watershed's background took it too -> stays out; 4: only the watershed ->
    # out; 5: another label is untouched; 6: a seed stays
    assert out.tolist() == [1, 0, 1, 0, 0, 2, 1]


def _rounds(method, seed, rounds=4):
    """The correction protocol on :func:`_lesion`: one 3×3 in-slice disc per round at the deepest
    point (in its slice) of the largest error component, valued with the truth there."""
    img, truth, seeds = _lesion(seed=seed)
    g = SeedGrower(img, spacing=SPACING, method=method)
    out = g.grow(seeds, background=BG)
    dice = [_dice(out, truth)]
    for _ in range(rounds):
        err = (out == 1) != (truth == 1)
        comps, _ = ndi.label(err)
        big = comps == 1 + int(np.argmax(np.bincount(comps.ravel())[1:]))
        z = int(np.argmax(big.sum(axis=(0, 1))))
        x, y = np.unravel_index(int(np.argmax(ndi.distance_transform_edt(big[:, :, z]))),
                                big.shape[:2])
        want = 1 if truth[x, y, z] else BG
        box = (slice(max(x - 1, 0), x + 2), slice(max(y - 1, 0), y + 2), z)
        seeds[box] = np.where((truth[box] == 1) == (want == 1), want, seeds[box])
        out = g.grow(seeds, background=BG)
        assert np.all(out[seeds == 1] == 1) and np.all(out[seeds == BG] == 0)   # seeds fixed
        dice.append(_dice(out, truth))
    return dice


def test_a_correction_round_that_lowered_the_default_does_not_lower_it():
    walk = _rounds("adaptive-walk", seed=2)
    basin = _rounds("adaptive-basin", seed=2)
    assert any(b < a - 1e-9 for a, b in zip(walk, walk[1:])), walk   # the default drops here
    assert all(b >= a - 1e-9 for a, b in zip(basin, basin[1:])), basin


def test_a_background_stroke_is_bounded_and_seeds_never_change_label():
    img, truth, seeds = _lesion(seed=4)
    seeds[14:17, 9:12, 8] = BG                         # a stroke on the slab the lesion leaks to
    g = SeedGrower(img, spacing=SPACING, method="adaptive-basin")
    out = g.grow(seeds, background=BG)
    body = g._body
    assert body.last_bounded and body.last_agreement >= grow_agree.AGREE
    assert np.all(out[seeds == 1] == 1) and np.all(out[seeds == BG] == 0)
    walk = SeedGrower(img, spacing=SPACING, method="adaptive-walk").grow(seeds, background=BG)
    shed = SeedGrower(img, spacing=SPACING, method="sobel-watershed").grow(seeds,
                                                                           background=BG)
    strokes = grow_basin.background_strokes(seeds, BG)
    bare = SeedGrower(img, spacing=SPACING, method="adaptive-walk").grow(
        np.where(strokes, 0, seeds), background=BG)
    want = (((walk == 1) | (bare == 1)) & (shed == 1)) | (seeds == 1)
    assert np.array_equal(out == 1, want)


def test_several_objects_are_the_default_voxel_for_voxel():
    img, truth, seeds = _lesion(leak=False)
    seeds[2:4, 20:22, 4] = 2
    seeds[20:22, 2:4, 4] = 3
    a = SeedGrower(img, method="adaptive-walk").grow(seeds, background=BG)
    g = SeedGrower(img, method="adaptive-basin")
    assert np.array_equal(g.grow(seeds, background=BG), a)
    assert g._body.last_agreement is None and g._body.bare is None   # nothing else grew


def test_the_live_regrow_after_strokes_and_erasing_equals_a_full_grow():
    img, truth, seeds = _lesion(seed=5)
    g = SeedGrower(img, spacing=SPACING, method="adaptive-basin")
    g.grow(seeds, background=BG)
    for paint in ((slice(10, 12), 14, 3, 1), (slice(14, 17), 10, 8, BG),
                  (slice(14, 17), 10, 8, 0)):                    # object, background, erased
        x, y, z, value = paint
        seeds[x, y, z] = value
        live = g.grow(seeds, background=BG)
        full = SeedGrower(img, spacing=SPACING, method="adaptive-basin").grow(seeds,
                                                                             background=BG)
        g.reset_front()
        assert np.array_equal(g.grow(seeds, background=BG), full)   # the exact re-grow
        assert np.all(live[seeds == 1] == 1) and np.all(live[seeds == BG] == 0)


@pytest.mark.parametrize("method", ["adaptive-basin"])
def test_the_api_grows_with_it(method):
    img, truth, seeds = _lesion(seed=3)
    out = tagcast.grow(img, seeds, background=BG, method=method, spacing=SPACING)
    assert np.all(out[seeds == 1] == 1)
    assert _dice(out, truth) > 0.5


def test_background_strokes_alone_leave_b_without_a_background():
    img, truth, seeds = _lesion(seed=6)
    seeds[seeds == BG] = 0
    seeds[0:3, 0:3, :] = BG                           # one background stroke, no dots
    seeds[14:17, 9:12, 8] = BG
    g = SeedGrower(img, spacing=SPACING, method="adaptive-basin")
    out = g.grow(seeds, background=BG)                # was: "background value 9 is not among…"
    assert np.all(out[seeds == 1] == 1) and np.all(out[seeds == BG] == 0)
    assert g._body.last_bounded                       # B is everything: the watershed's object
    shed = SeedGrower(img, spacing=SPACING, method="sobel-watershed").grow(seeds, background=BG)
    assert np.array_equal(out == 1, (shed == 1) | (seeds == 1))
