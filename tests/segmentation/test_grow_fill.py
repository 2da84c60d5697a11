"""``"adaptive-fill"`` (segmentation/grow_fill.py): the default ``"adaptive-walk"`` grow, an
object's rim voxels left to the background given to it where ``"growcut"`` gives them and their
intensity is closer to its seeds than to the background's."""

from __future__ import annotations

import numpy as np
import pytest
import tagcast
from tagcast.segmentation import grow_fill
from tagcast.segmentation.grow import SeedGrower

from benchmarks import grow_cases as gc

BG = gc.BACKGROUND


def _dice(pred, truth):
    ids = [int(i) for i in np.unique(truth) if i]
    return float(np.mean([2.0 * np.count_nonzero((pred == v) & (truth == v))
                          / (np.count_nonzero(pred == v) + np.count_nonzero(truth == v))
                          for v in ids]))


@pytest.fixture(scope="module")
def nuclei():
    """The benchmark's synthetic 3D nuclei generator at 40³ (8 nuclei), seeded as the benchmark
    seeds (three discs per nucleus at their cores, background dots far from them)."""
    img, truth, _, _ = gc.nuclei_case(n=40, count=8, seed=3)
    return img, truth, gc.draw_seeds(truth)


def test_a_rim_voxel_is_filled_only_next_to_its_object_and_closer_to_its_seeds():
    walked = np.array([[[0, 1, 0, 0, 0, 0]]])
    cut = np.array([[[1, 1, 1, 1, 0, 1]]])
    img = np.array([[[9., 10., 10., 9., 0., 1.]]])
    seeds = np.array([[[0, 1, 0, 0, 2, 0]]])
    out = grow_fill.fill_rims(walked, cut, img, seeds, objects=[1], background=2)
    # voxels 0 and 2 are face neighbours of the object; 3 is two steps away; 5 is like the
    # background's seed (1 against 0, the object's 10)
    assert out.tolist() == [[[1, 1, 1, 0, 0, 0]]]
    assert grow_fill.fill_rims(walked, cut, img, seeds, objects=[1], background=None) is walked
    far = img.copy()
    far[0, 0, 0] = 4.0    # nearer the background's 0 than the object's 10 (both spreads tiny)
    assert grow_fill.fill_rims(walked, cut, far, seeds, objects=[1], background=2)[0, 0, 0] == 0


def test_a_seed_voxel_is_never_filled():
    walked = np.array([[[0, 1, 0, 0]]])
    cut = np.array([[[1, 1, 1, 0]]])
    img = np.array([[[10., 10., 10., 0.]]])
    seeds = np.array([[[2, 1, 0, 2]]])   # voxel 0: a background seed of the object's intensity
    assert grow_fill.fill_rims(walked, cut, img, seeds, objects=[1], background=2).tolist() \
        == [[[0, 1, 1, 0]]]


def test_round_0_on_synthetic_nuclei_beats_the_old_default_and_seeds_keep_their_label(nuclei):
    img, truth, seeds = nuclei
    walk = SeedGrower(img, method="adaptive-walk").grow(seeds, background=BG)
    grower = SeedGrower(img, method="adaptive-fill")
    fill = grower.grow(seeds, background=BG)
    # the walk under-grows the nuclei (their models refuse the dimmer rims); the fill takes them
    assert grower._body.last_filled > 0
    assert _dice(fill, truth) > _dice(walk, truth) + 0.05
    changed = fill != walk
    assert np.all(walk[changed] == 0)          # only voxels the walk left unlabelled change
    painted = (seeds != 0) & (seeds != BG)
    assert np.array_equal(fill[painted], seeds[painted])
    assert np.all(fill[seeds == BG] == 0)


def test_after_reset_front_a_grow_equals_a_fresh_growers(nuclei):
    img, truth, seeds = nuclei
    grower = SeedGrower(img, method="adaptive-fill")
    grower.grow(seeds, background=BG)
    more = seeds.copy()
    z, y, x = np.argwhere(truth == 2)[0]
    more[z, y, x] = 2                          # a correction stroke: the front continues
    grower.grow(more, background=BG)
    grower.reset_front()
    again = grower.grow(more, background=BG)
    assert np.array_equal(again, SeedGrower(img, method="adaptive-fill").grow(more,
                                                                              background=BG))
    erased = more.copy()
    erased[seeds == 1] = 0                      # seeds erased: a full grow either way
    assert np.array_equal(grower.grow(erased, background=BG),
                          SeedGrower(img, method="adaptive-fill").grow(erased, background=BG))


def test_without_background_seeds_it_is_the_walk(nuclei):
    img, _, seeds = nuclei
    objects = np.where(seeds == BG, 0, seeds)
    assert np.array_equal(SeedGrower(img, method="adaptive-fill").grow(objects),
                          SeedGrower(img, method="adaptive-walk").grow(objects))


def test_the_api_and_the_method_list_name_it(nuclei):
    img, _, seeds = nuclei
    assert "adaptive-fill" in tagcast.segmentation.GROW_METHODS
    out = tagcast.grow(img, seeds, background=BG, method="adaptive-fill")
    assert np.array_equal(out, SeedGrower(img, method="adaptive-fill").grow(seeds,
                                                                            background=BG))
