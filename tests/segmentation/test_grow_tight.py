"""``"adaptive-tight"``: adaptive, whose diagonal steps pay the ridge of the lowest staircase
around them — a wall closed to 6-connected paths stays closed to its 26-connected front."""

import numpy as np
import pytest
from tagcast.segmentation import GROW_METHODS, SeedGrower, grow_from_seeds
from tagcast.segmentation import grow_kernels as gk
from tagcast.segmentation import grow_tight as gt
from tagcast.segmentation.grow import DEFAULT_METHOD

BG = 9


def _scene(seed=3):
    """A noisy bright ball (value 3's object) and a dimmer box (value 5's) in a body, seeds
    for both and background dots."""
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


def _front(kernel, relief, seeds):
    """Labels (label indices, -1 unreached) of ``kernel`` on a hand-made relief: flat
    intensity, no model costs, 26 neighbours; ``seeds`` holds label index + 1."""
    shape = np.asarray(relief.shape, np.int64)
    n = relief.size
    ir = np.zeros((n, 2), np.float32)
    ir[:, 1] = relief.ravel()
    flat = seeds.ravel()
    seed_index = np.flatnonzero(flat)
    dist = np.full(n, np.inf, np.float32)
    dist[seed_index] = 0.0
    label = np.full(n, -1, np.int32)
    label[seed_index] = flat[seed_index] - 1
    ridge = np.zeros(n, np.float32)
    offsets, lengths = gk.neighbour_offsets((1.0, 1.0, 1.0), 26)
    bins = np.zeros((n, 0), np.uint8)
    tables = np.zeros((2, 0, 1))
    heap, pos = gk.new_heap(n)
    dbits = dist.view(np.uint32)
    heap, size = gk.push_seeds(heap, pos, dbits, 0, seed_index)
    kernel(shape, offsets, lengths, ir, bins, tables, dist, dbits, ridge, label, heap, pos,
           size, 0.05, 10 ** 7)
    return label.reshape(relief.shape)


def _diagonal_wall(n=16):
    """One slice whose relief is 100 on the diagonal y == x (a wall 8-connected in the slice:
    closed to 4-connected paths, with a corner gap at every step) and 0 elsewhere; a seed of
    label 1 right above the wall and one of label 2 far below it."""
    relief = np.zeros((1, n, n), np.float32)
    idx = np.arange(n)
    relief[0, idx, idx] = 100.0
    seeds = np.zeros(relief.shape, np.int32)
    seeds[0, 4, 6] = 1          # above the diagonal (x > y), next to the wall
    seeds[0, n - 1, 0] = 2      # below it (x < y), in the far corner
    return relief, seeds


def test_listed_and_the_default_unchanged():
    assert "adaptive-tight" in GROW_METHODS
    assert DEFAULT_METHOD == "adaptive"


def test_staircases_of_a_face_an_edge_and_a_corner_step():
    offsets = np.array([[0, 0, 1], [0, 1, 1], [1, 1, 1]], np.int64)
    first, second, n = gt.staircases(offsets, 10, 10)
    assert list(n) == [0, 2, 6]
    assert sorted(first[1, :2]) == [1, 10]                 # via (0,0,1) or (0,1,0)
    assert np.array_equal(first[1, :2], second[1, :2])
    pairs = sorted(zip(first[2], second[2]))               # (face voxel, edge voxel) of each order
    assert pairs == [(1, 11), (1, 101), (10, 11), (10, 110), (100, 101), (100, 110)]


def test_the_default_front_cuts_the_diagonal_wall_and_the_tight_front_does_not():
    relief, seeds = _diagonal_wall()
    y, x = np.mgrid[:16, :16]
    above, below = (x > y)[None], (x < y)[None]
    mixed = _front(gk.grow_front_mixed, relief, seeds)
    tight = _front(gt.grow_front_tight, relief, seeds)
    # the adaptive front steps through the wall's corner gaps for free: label 1 takes voxels
    # below the wall (nearer its seed than label 2's, on the same ridge 0)
    assert np.count_nonzero(mixed[below] == 0) > 20
    # the tight front has to climb the wall to get there: each side keeps its own seed's label
    assert np.all(tight[above] == 0) and np.all(tight[below] == 1)


def test_with_6_neighbours_it_is_adaptive_voxel_for_voxel_and_with_26_it_differs():
    img, seeds = _scene()
    tight6 = grow_from_seeds(img, seeds, background=BG, method="adaptive-tight", connectivity=6)
    six = grow_from_seeds(img, seeds, background=BG, connectivity=6)
    assert np.array_equal(tight6, six)
    tight = grow_from_seeds(img, seeds, background=BG, method="adaptive-tight")
    assert np.count_nonzero(tight != grow_from_seeds(img, seeds, background=BG)) > 0
    assert np.count_nonzero(tight == 3) > 50 and np.count_nonzero(tight == 5) > 50


def test_seed_voxels_keep_their_values():
    img, seeds = _scene()
    grower = SeedGrower(img, method="adaptive-tight")
    for round_ in range(3):
        out = grower.grow(seeds, background=BG)
        painted = seeds != 0
        want = np.where(seeds == BG, 0, seeds)
        assert np.array_equal(out[painted], want[painted])
        seeds = seeds.copy()
        seeds[2 + round_, 20, 4:7] = 5 if round_ % 2 else BG   # a correction stroke each round


def test_a_continued_front_after_reset_is_a_fresh_grow_and_model_only_is_honoured():
    img, seeds = _scene()
    grower = SeedGrower(img, method="adaptive-tight")
    grower.grow(seeds, background=BG)
    more = seeds.copy()
    more[5, 2, 14] = 3
    grower.grow(more, background=BG)
    assert grower.last_was_incremental
    grower.reset_front()
    again = grower.grow(more, background=BG)
    assert not grower.last_was_incremental
    assert np.array_equal(again, SeedGrower(img, method="adaptive-tight").grow(more,
                                                                               background=BG))
    kept = SeedGrower(img, method="adaptive-tight").grow(seeds, background=BG, model_only=(5,))
    assert not np.any(kept == 5)                       # 5 fits the models, grows nothing


@pytest.mark.parametrize("option", [{"seed_relief": "voxel"}, {"relief_floor": 0.5}])
def test_the_adaptive_options_reach_the_grow(option):
    img, seeds = _scene()
    spacing = (4.0, 1.0, 1.0)                  # thick slices: the relief floor applies
    grow = lambda method, **kw: grow_from_seeds(img, seeds, background=BG, method=method,  # noqa: E731
                                                spacing=spacing, connectivity=6, **kw)
    assert np.array_equal(grow("adaptive-tight", **option), grow("adaptive", **option))
    assert not np.array_equal(grow("adaptive-tight", **option), grow("adaptive-tight"))
