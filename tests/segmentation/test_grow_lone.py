"""``"adaptive-lone"``: adaptive, with a 6-connected front where one object is seeded alone."""

import numpy as np
import pytest
from tagcast.segmentation import GROW_METHODS, SeedGrower, grow_from_seeds
from tagcast.segmentation import grow_lone as gl
from tagcast.segmentation.errors import SegmentationError
from tagcast.segmentation.grow import CONNECTIVITY, DEFAULT_METHOD

BG = 9


def _scene(seed=3):
    """A noisy bright ball (value 3's object) and a dimmer box (value 5's) in a body, seeds
    for both and background dots: a grow where 6 and 26 neighbours give different labels."""
    rng = np.random.default_rng(seed)
    z, y, x = np.mgrid[:10, :28, :28]
    img = 40.0 + rng.normal(0, 9.0, z.shape)
    ball = (z - 5) ** 2 + (y - 9) ** 2 + (x - 9) ** 2 < 30
    box = (abs(y - 19) < 5) & (abs(x - 19) < 5) & (abs(z - 5) < 4)
    img[ball] += 45.0
    img[box] += 25.0
    seeds = np.zeros(img.shape, np.int16)
    seeds[5, 8:11, 8:11] = 3
    seeds[5, 18:21, 18:21] = 5
    seeds[::3, ::6, 0] = BG
    seeds[::3, 0, ::6] = BG
    seeds[::3, 27, ::9] = BG
    return img, seeds


def _adaptive(img, seeds, connectivity, **kw):
    return SeedGrower(img, connectivity=connectivity).grow(seeds, background=BG, **kw)


def test_listed_and_the_rule_on_values():
    assert "adaptive-lone" in GROW_METHODS
    assert DEFAULT_METHOD == "adaptive-walk"     # this candidate did not replace the default
    assert gl.lone_object([3, BG], BG) and gl.lone_object([3], None)
    assert not gl.lone_object([3, 5, BG], BG) and not gl.lone_object([3, 5], None)
    assert gl.lone_object([BG, 4], BG)


def test_a_lone_object_grows_as_adaptive_with_6_neighbours_and_the_default_stays_26():
    img, seeds = _scene()
    seeds[seeds == 5] = 0                      # the ball alone against the background
    lone = grow_from_seeds(img, seeds, background=BG, method="adaptive-lone")
    six, many = _adaptive(img, seeds, 6), _adaptive(img, seeds, 26)
    assert np.array_equal(lone, six)
    assert np.count_nonzero(six != many) > 0   # the rule changes something here…
    default = grow_from_seeds(img, seeds, background=BG)
    assert CONNECTIVITY == 26 and np.array_equal(default, many)   # …and the default is as was


def test_several_objects_grow_as_adaptive_voxel_for_voxel():
    img, seeds = _scene()
    lone = grow_from_seeds(img, seeds, background=BG, method="adaptive-lone")
    assert np.array_equal(lone, _adaptive(img, seeds, 26))
    assert np.count_nonzero(lone == 3) > 50 and np.count_nonzero(lone == 5) > 50


def test_a_model_only_object_counts_as_a_second_object():
    img, seeds = _scene()
    grower = SeedGrower(img, method="adaptive-lone")
    out = grower.grow(seeds, background=BG, model_only=(5,))
    assert np.array_equal(out, _adaptive(img, seeds, 26, model_only=(5,)))


def test_the_rule_follows_the_seeds_from_grow_to_grow_and_each_equals_a_fresh_grow():
    img, seeds = _scene()
    alone = seeds.copy()
    alone[alone == 5] = 0
    grower = SeedGrower(img, method="adaptive-lone")
    first = grower.grow(alone, background=BG)
    assert np.array_equal(first, _adaptive(img, alone, 6))
    more = alone.copy()
    more[5, 2, 14] = 3                         # one more stroke of the same lone object
    grower.grow(more, background=BG)
    assert grower.last_was_incremental        # the 6-connected front continued
    both = grower.grow(seeds, background=BG)  # a second object: 26 neighbours, a new front
    assert not grower.last_was_incremental
    assert np.array_equal(both, _adaptive(img, seeds, 26))
    again = grower.grow(alone, background=BG)  # the box's seeds erased: alone again
    assert np.array_equal(again, _adaptive(img, alone, 6))
    grower.reset_front()
    assert np.array_equal(grower.grow(more, background=BG), _adaptive(img, more, 6))


def test_connectivity_is_refused_and_the_adaptive_options_are_read():
    img, seeds = _scene()
    with pytest.raises(SegmentationError, match="connectivity is not an option of the "
                                                "'adaptive-lone' grow method"):
        SeedGrower(img, method="adaptive-lone", connectivity=26)
    seeds[seeds == 5] = 0
    out = grow_from_seeds(img, seeds, background=BG, method="adaptive-lone", seed_relief="voxel")
    want = SeedGrower(img, connectivity=6, seed_relief="voxel").grow(seeds, background=BG)
    assert np.array_equal(out, want)
