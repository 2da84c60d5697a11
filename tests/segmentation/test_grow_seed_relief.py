"""SeedGrower(seed_relief=): a stroke painted on an edge does not flood the next basin for free.

The mechanism of the shared-MR liver collapse (docs/grow.md, "One background dab that shrinks
the liver, measured"), on a small synthetic volume: an object whose own front must climb a
faint step inside it, and one background dab painted across the object's edge.  By default
the dab's seeds start at ridge 0, so from the voxel on the object's side of the edge the
background floods the object's far part below the step the object itself had to climb."""

import heapq

import numpy as np
import pytest
from tagcast.segmentation import SegmentationError
from tagcast.segmentation import grow_kernels as gk
from tagcast.segmentation import seed_ridge
from tagcast.segmentation.grow import SeedGrower

BG = 9


def _scene(dab_x=(29, 32)):
    rng = np.random.default_rng(7)
    shape = (8, 40, 40)
    img = np.full(shape, 200.0)
    img[:, :, :30] = 100.0          # the object: x < 30, the bright background beyond
    img[:, :, 15:30] += 8.0         # a faint step inside the object, its front must climb it
    img += rng.normal(0, 2.0, shape)
    seeds = np.zeros(shape, np.int16)
    seeds[3:5, 18:22, 3:6] = 1      # the object's stroke, far from its edge
    seeds[3:5, 18:22, 36:39] = BG   # background on the bright side (the dab: < 1.5x its seeds)
    dab = seeds.copy()
    dab[4, 19:22, slice(*dab_x)] = BG   # one background dab on the edge (the step: x 29 | 30)
    return img, seeds, dab


def _object_kept(out):
    return float((out[:, :, :29] == 1).mean())   # the object's voxels the dab was not on


# a dab across the edge into the flat bright ground (x 29-31), and one wholly on the edge (29-30)
ACROSS, ON_EDGE = (29, 32), (29, 31)


@pytest.mark.parametrize("dab_x", [ACROSS, ON_EDGE])
def test_by_default_one_dab_on_the_edge_takes_the_objects_far_part(dab_x):
    img, seeds, dab = _scene(dab_x)
    grower = SeedGrower(img)
    assert _object_kept(grower.grow(seeds, background=BG)) == 1.0
    assert _object_kept(grower.grow(dab, background=BG)) < 0.7   # the mechanism, reproduced


# "stroke" starts the whole dab at its lowest voxel: across the edge that is the flat bright
# ground, and the dab floods the object as by default (docs/grow.md) — so only on the edge here
@pytest.mark.parametrize("mode, dab_x", [("voxel", ACROSS), ("voxel", ON_EDGE),
                                         ("stroke", ON_EDGE)])
def test_with_seed_relief_the_dab_takes_its_side_only(mode, dab_x):
    img, seeds, dab = _scene(dab_x)
    grower = SeedGrower(img, seed_relief=mode)
    assert _object_kept(grower.grow(seeds, background=BG)) == 1.0
    continued = grower.grow(dab, background=BG)           # the live re-grow after the dab
    assert grower.last_was_incremental
    grower.reset_front()
    fresh = grower.grow(dab, background=BG)
    assert np.array_equal(continued, fresh)
    assert _object_kept(fresh) == 1.0
    assert np.all(fresh[:, :, 30:] == 0)                  # the bright side stays background
    assert np.all(fresh[dab == BG] == 0) and np.all(fresh[dab == 1] == 1)


def test_a_stroke_starts_at_its_lowest_relief_and_strokes_split_by_value():
    grid = (1, 3, 6)
    relief = np.array([[1, 2, 3, 9, 8, 7],
                       [0, 0, 0, 0, 0, 0],
                       [5, 6, 0, 4, 4, 4]], np.float32).ravel()
    seeds = np.array([[1, 1, 2, 2, 1, 1],      # value 1 twice (two strokes), value 2 between
                      [0, 0, 0, 0, 0, 0],
                      [3, 3, 0, 1, 1, 1]]).ravel()
    index = np.flatnonzero(seeds)
    got = seed_ridge.start_ridge(relief, index, seeds[index], grid, "stroke")
    # strokes: 1 at (0,0)-(0,1) -> 1; 2 at (0,2)-(0,3) -> 3; 1 at (0,4)-(0,5) -> 7;
    # 3 at (2,0)-(2,1) -> 5; 1 at (2,3)-(2,5) -> 4
    assert got.tolist() == [1, 1, 3, 3, 7, 7, 5, 5, 4, 4, 4]
    assert seed_ridge.start_ridge(relief, index, seeds[index], grid, "voxel").tolist() == \
        relief[index].tolist()


def _reference(shape, offsets, lengths, ir, dist, ridge, label, seeds, alpha):
    """A textbook Dijkstra of the mixed front whose seeds start at ``ridge[seed]``."""
    dist, ridge, label = dist.copy(), ridge.copy(), label.copy()
    start = {int(s): float(ridge[s]) for s in seeds}
    A, B, C = shape
    heap = [(0.0, int(v)) for v in seeds]
    heapq.heapify(heap)
    while heap:
        d, p = heapq.heappop(heap)
        if d != dist[p]:
            continue
        dp = start.get(p, float(dist[p]))
        a, b, c = p // (B * C), (p // C) % B, p % C
        for k, (da, db, dc) in enumerate(offsets):
            na, nb, nc = a + da, b + db, c + dc
            if not (0 <= na < A and 0 <= nb < B and 0 <= nc < C):
                continue
            q = (na * B + nb) * C + nc
            if int(q) in start:
                continue
            rq, rp = ir[q, 1], ridge[p]
            climb = float(rq - rp) if rq > rp else 0.0
            nd = np.float32(dp + climb + alpha * float(lengths[k])
                            * abs(float(ir[p, 0] - ir[q, 0])))
            if nd < dist[q]:
                dist[q], ridge[q], label[q] = nd, max(rq, rp), label[p]
                heapq.heappush(heap, (float(nd), q))
    return dist, label


def test_the_front_with_seed_start_ridges_equals_a_textbook_dijkstra():
    rng = np.random.default_rng(5)
    shape = (5, 13, 11)
    n = int(np.prod(shape))
    ir = np.stack([rng.normal(0, 3, n), np.abs(rng.normal(0, 2, n))], 1).astype(np.float32)
    seeds = rng.choice(n, 15, replace=False)
    dist = np.full(n, np.inf, np.float32)
    dist[seeds] = 0.0
    label = np.full(n, -1, np.int32)
    label[seeds] = rng.integers(0, 3, seeds.size)
    ridge = np.zeros(n, np.float32)
    ridge[seeds] = ir[seeds, 1]            # what seed_relief="voxel" sets
    offsets, lengths = gk.neighbour_offsets((1.0, 1.0, 1.5), 26)
    want_dist, want_label = _reference(shape, offsets, lengths, ir, dist, ridge, label, seeds,
                                       0.05)
    bins = np.zeros((n, 0), np.uint8)
    tables = np.zeros((3, 0, 1), np.float32)
    heap, pos = gk.new_heap(n)
    dbits = dist.view(np.uint32)
    heap, size = gk.push_seeds(heap, pos, dbits, 0, seeds)
    while size > 0:
        heap, size, _ = gk.grow_front_mixed(np.array(shape, np.int64), offsets, lengths, ir,
                                            bins, tables, dist, dbits, ridge, label, heap,
                                            pos, size, 0.05, 40)
    assert np.array_equal(label, want_label)
    assert np.array_equal(dist, want_dist)
    assert np.all(dist[seeds] == 0)
    free = np.setdiff1d(np.arange(n), seeds)
    assert np.all(dist[free] >= ridge[free] - 1e-5)   # every path pays its start ridge


def test_a_bad_seed_relief_is_refused():
    with pytest.raises(SegmentationError, match="seed_relief"):
        SeedGrower(np.zeros((4, 4, 4)), seed_relief="yes")


def test_the_seed_ridge_docstring_example_holds():
    import doctest

    result = doctest.testmod(seed_ridge)
    assert result.attempted > 0 and result.failed == 0
