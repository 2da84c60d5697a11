"""The grow front against a plain reference: Dijkstra with Python's heapq on (distance, voxel),
the same step costs in the same float32 rounding — the numba front must give the same labels
and distances, voxel for voxel, with 6 and 26 neighbours, on grids whose front outgrows the
heap's first allocation."""

import heapq

import numpy as np
import pytest
from tagcast.segmentation import grow_kernels as gk


def _scene(shape, seed, n_seeds, n_labels):
    rng = np.random.default_rng(seed)
    n = int(np.prod(shape))
    image = rng.normal(0, 3, n).astype(np.float32)
    relief = np.abs(rng.normal(0, 2, n)).astype(np.float32)
    bins = rng.integers(0, 8, (n, 2)).astype(np.uint8)
    tables = -np.abs(rng.normal(0, 1, (n_labels, 2, 8))).astype(np.float32)
    state = np.full(n, gk.FREE, np.uint8)
    state[rng.random(n) < 0.05] = gk.LOCKED
    seeds = rng.choice(np.flatnonzero(state == gk.FREE), n_seeds, replace=False)
    state[seeds] = gk.SEED
    label = np.full(n, -1, np.int32)
    label[seeds] = rng.integers(0, n_labels, n_seeds)
    dist = np.where(state == gk.FREE, np.float32(np.inf), np.float32(0.0))
    return image, relief, bins, tables, state, dist, label, seeds


def _reference(shape, offsets, lengths, image, relief, bins, tables, state, dist, label, seeds,
               alpha):
    """The mixed front as a textbook Dijkstra (heapq, lazy entries, ties by voxel index)."""
    dist, label = dist.copy(), label.copy()
    ridge = np.zeros(dist.size, np.float32)
    A, B, C = shape
    heap = [(np.float32(0.0), int(v)) for v in seeds]
    heapq.heapify(heap)
    while heap:
        d, p = heapq.heappop(heap)
        if d != dist[p]:
            continue
        a, b, c = p // (B * C), (p // C) % B, p % C
        for k, (da, db, dc) in enumerate(offsets):
            na, nb, nc = a + da, b + db, c + dc
            if not (0 <= na < A and 0 <= nb < B and 0 <= nc < C):
                continue
            q = (na * B + nb) * C + nc
            if state[q] != gk.FREE:
                continue
            rq, rp = relief[q], ridge[p]
            climb = float(rq - rp) if rq > rp else 0.0
            cost = -sum(float(tables[label[p], f, bins[q, f]]) for f in range(2))
            nd = np.float32(float(dist[p]) + climb + alpha * float(lengths[k])
                            * (abs(float(image[p] - image[q])) + cost))
            if nd < dist[q]:
                dist[q], ridge[q], label[q] = nd, max(rq, rp), label[p]
                heapq.heappush(heap, (nd, q))
    return dist, label


@pytest.mark.parametrize("connectivity", [6, 26])
@pytest.mark.parametrize("shape, n_seeds", [((9, 11, 13), 12), ((1, 60, 60), 1200)])
def test_the_front_equals_a_textbook_dijkstra(connectivity, shape, n_seeds):
    image, relief, bins, tables, state, dist, label, seeds = _scene(shape, 3, n_seeds, 4)
    offsets, lengths = gk.neighbour_offsets((1.0, 1.0, 2.0), connectivity)
    want_dist, want_label = _reference(shape, offsets, lengths, image, relief, bins, tables,
                                       state, dist, label, seeds, 0.05)
    heap, pos = gk.new_heap(dist.size)
    first_capacity = heap.shape[0]
    dbits = dist.view(np.uint32)
    heap, size = gk.push_seeds(heap, pos, dbits, 0, seeds)
    ridge = np.zeros(dist.size, np.float32)
    ir = np.stack([image, relief], axis=1)   # locked and seed voxels hold distance 0
    pops, most = 0, 0
    while size > 0:   # in slices of 50 pops, as the grower runs it between cancel checks
        heap, size, done = gk.grow_front_mixed(np.array(shape, np.int64), offsets, lengths,
                                               ir, bins, tables, dist, dbits, ridge, label,
                                               heap, pos, size, 0.05, 50)
        pops += done
        most = max(most, heap.shape[0])
    np.testing.assert_array_equal(label, want_label)
    np.testing.assert_array_equal(dist, want_dist)
    assert pops == np.count_nonzero(np.isfinite(dist) & (state != gk.LOCKED))  # each voxel once
    assert np.all(pos == -1)
    if n_seeds > first_capacity:
        assert most > first_capacity   # the heap array grew past its first allocation



def _run_mixed(shape, offsets, lengths, image, relief, bins, tables, dist, label, seeds, alpha):
    dist, label = dist.copy(), label.copy()
    heap, pos = gk.new_heap(dist.size)
    dbits = dist.view(np.uint32)
    heap, size = gk.push_seeds(heap, pos, dbits, 0, seeds)
    ridge = np.zeros(dist.size, np.float32)
    ir = np.stack([image, relief], axis=1)
    pops = 0
    while size > 0:
        heap, size, done = gk.grow_front_mixed(np.array(shape, np.int64), offsets, lengths,
                                               ir, bins, tables, dist, dbits, ridge, label,
                                               heap, pos, size, alpha, 37)
        pops += done
    return dist, label, pops


@pytest.mark.parametrize("connectivity", [6, 26])
@pytest.mark.parametrize("shape", [(9, 11, 13), (1, 40, 50), (3, 3, 3)])
def test_the_front_equals_a_textbook_dijkstra_where_paths_tie(connectivity, shape):
    """Integer intensities, reliefs and costs on a flat grid: many neighbours sit at exactly
    the distance the climb alone offers (``dp + climb == dq``) or at the popped voxel's own
    (``dq == dp``), where the front's candidate test (listed without a branch) must skip them
    exactly as the reference's ``nd < dist[q]`` does."""
    image, relief, bins, tables, state, dist, label, seeds = _scene(shape, 5, 4, 3)
    rng = np.random.default_rng(11)
    image = rng.integers(0, 3, image.size).astype(np.float32)
    relief = rng.integers(0, 2, relief.size).astype(np.float32)
    tables = -rng.integers(0, 2, tables.shape).astype(np.float32)
    offsets, lengths = gk.neighbour_offsets((1.0, 1.0, 1.0), connectivity)
    want_dist, want_label = _reference(shape, offsets, lengths, image, relief, bins, tables,
                                       state, dist, label, seeds, 1.0)
    got_dist, got_label, pops = _run_mixed(shape, offsets, lengths, image, relief, bins,
                                           tables, dist, label, seeds, 1.0)
    np.testing.assert_array_equal(got_label, want_label)
    np.testing.assert_array_equal(got_dist, want_dist)
    assert pops == np.count_nonzero(np.isfinite(want_dist) & (state != gk.LOCKED))
    # the grid holds the ties the test is about
    assert np.unique(want_dist[np.isfinite(want_dist)]).size < want_dist.size // 2

def test_heap_pops_in_order_after_decrease_keys():
    rng = np.random.default_rng(0)
    n = 3000
    keys = rng.random(n).astype(np.float32) * 100
    heap, pos = gk.new_heap(n)
    bits = keys.view(np.uint32)
    heap, size = gk.push_seeds(heap, pos, bits, 0, np.arange(n))
    lower = rng.choice(n, 500, replace=False)       # decrease-key: move up in place
    keys[lower] *= np.float32(0.5)
    for v in lower:
        size = gk.heap_push(heap, pos, size, v, bits[v])
    assert size == n
    out = []
    while size:
        v, size = gk.heap_pop(heap, pos, size)
        out.append(v)
    order = np.lexsort((np.arange(n), keys))          # by distance, ties by voxel index
    np.testing.assert_array_equal(out, order)
