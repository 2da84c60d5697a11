"""``"adaptive-bgedge"``: background strokes start at the relief they are painted on.

The one-object drop of the correction benchmark on a small synthetic volume (the scene of
test_grow_seed_relief: an object whose own front climbs a faint step inside it, and one
background correction dab painted across the object's edge): the default's dab floods the
object's far part and the object's Dice falls; with ``"adaptive-bgedge"`` the dab takes its own
side only and the Dice does not fall.  Seeds never change label; background dots and object
strokes start at 0 (the grow equals the default's where no background stroke has two voxels); a
continued front and a fresh grower agree."""

import numpy as np
import pytest
from tagcast import grow as api_grow
from tagcast.segmentation import grow_bgedge
from tagcast.segmentation.grow import SeedGrower, grow_from_seeds

from tests.segmentation.test_grow_seed_relief import BG, _scene as edge_scene


def _scene(dab_x=(29, 32)):
    # test_grow_seed_relief's scene (the image, the strokes, the dab across the edge) and its truth
    img, seeds, dab = edge_scene(dab_x)
    truth = np.zeros(img.shape, np.int16)
    truth[:, :, :29] = 1            # the drawn outline ends a voxel short of the image's edge
    #                                 (partial volume): the dab lies on truth background only
    return img, seeds, dab, truth


def _dice(out, truth):
    p, t = out == 1, truth == 1
    return 2.0 * np.count_nonzero(p & t) / (np.count_nonzero(p) + np.count_nonzero(t))


def test_a_background_dab_on_the_edge_does_not_lower_the_dice_where_the_default_did():
    img, seeds, dab, truth = _scene()
    old = SeedGrower(img, method="adaptive-walk")
    before_old = _dice(old.grow(seeds, background=BG), truth)
    after_old = _dice(old.grow(dab, background=BG), truth)
    assert after_old < before_old - 0.2           # the default's drop, reproduced
    new = SeedGrower(img, method="adaptive-bgedge")
    before = _dice(new.grow(seeds, background=BG), truth)
    after = _dice(new.grow(dab, background=BG), truth)
    assert before == pytest.approx(before_old)
    assert after >= before > 0.95


def test_seed_voxels_never_change_label():
    img, seeds, dab, _ = _scene()
    grower = SeedGrower(img, method="adaptive-bgedge")
    for s in (seeds, dab):
        out = grower.grow(s, background=BG)
        assert np.all(out[s == 1] == 1) and np.all(out[s == BG] == 0)


def test_a_continued_front_ends_as_a_fresh_grow():
    img, seeds, dab, _ = _scene()
    grower = SeedGrower(img, method="adaptive-bgedge")
    grower.grow(seeds, background=BG)
    continued = grower.grow(dab, background=BG)
    assert grower.last_was_incremental
    fresh = SeedGrower(img, method="adaptive-bgedge").grow(dab, background=BG)
    assert np.array_equal(continued, fresh)
    grower.reset_front()
    assert np.array_equal(grower.grow(dab, background=BG), fresh)


def test_a_dot_joined_by_a_stroke_makes_the_next_grow_a_full_one():
    img, seeds, _, _ = _scene()
    dots = seeds.copy()
    dots[dots == BG] = 0
    dots[4, 10, 36] = BG                          # one background dot: it starts at 0
    grower = SeedGrower(img, method="adaptive-bgedge")
    grower.grow(dots, background=BG)
    joined = dots.copy()
    joined[4, 10:13, 33:37] = BG                  # a stroke through the dot: its start rises
    out = grower.grow(joined, background=BG)
    assert not grower.last_was_incremental
    fresh = SeedGrower(img, method="adaptive-bgedge").grow(joined, background=BG)
    assert np.array_equal(out, fresh)


def test_only_background_strokes_of_two_voxels_or_more_start_at_their_relief():
    relief = np.array([0.0, 3.0, 5.0, 1.0, 0.5, 2.0], np.float32)
    seeds = np.array([9, 9, 0, 1, 9, 1])          # a 2-voxel background stroke, objects, a dot
    index = np.flatnonzero(seeds)
    got = grow_bgedge.background_start(relief, index, seeds[index], (1, 1, 6), 9)
    assert got.tolist() == [0.0, 3.0, 0.0, 0.0, 0.0]
    none = grow_bgedge.background_start(relief, index, seeds[index], (1, 1, 6), None)
    assert not none.any()


def test_with_dots_only_it_is_the_default_voxel_for_voxel():
    img, seeds, _, _ = _scene()
    dots = seeds.copy()
    dots[dots == BG] = 0
    dots[1:8:3, 2:40:6, 34:40:5] = BG             # single-voxel background dots
    a = grow_from_seeds(img, dots, background=BG, method="adaptive-walk")
    b = grow_from_seeds(img, dots, background=BG, method="adaptive-bgedge")
    assert np.array_equal(a, b)


def test_three_objects_walk_as_the_default_does():
    rng = np.random.default_rng(2)
    img = rng.normal(0, 3.0, (6, 30, 30)).astype(np.float32)
    img[:, :, 10:20] += 40.0
    img[:, :, 20:] += 80.0
    seeds = np.zeros(img.shape, np.int16)
    seeds[3, 15, 4], seeds[3, 15, 15], seeds[3, 15, 25] = 1, 2, 3
    a = grow_from_seeds(img, seeds, method="adaptive-walk")
    b = grow_from_seeds(img, seeds, method="adaptive-bgedge")
    assert np.array_equal(a, b)                    # no background: every seed starts at 0


def test_with_three_objects_and_background_strokes_it_is_adaptive_walk():
    img, seeds, dab, _ = _scene()
    three = dab.copy()
    three[3:5, 5:8, 3:6] = 2                      # two more objects inside the first one
    three[3:5, 30:33, 3:6] = 3
    a = grow_from_seeds(img, three, background=BG, method="adaptive-walk")
    b = grow_from_seeds(img, three, background=BG, method="adaptive-bgedge")
    assert np.array_equal(a, b)


def test_the_api_takes_the_method_and_refuses_seed_relief():
    img, seeds, dab, _ = _scene()
    out = api_grow(img, dab, background=BG, method="adaptive-bgedge")
    assert np.all(out[:, :, :29][dab[:, :, :29] == 0] == 1)
    with pytest.raises(Exception, match="seed_relief is not an option of the 'adaptive-bgedge'"):
        SeedGrower(img, method="adaptive-bgedge", seed_relief="voxel")
