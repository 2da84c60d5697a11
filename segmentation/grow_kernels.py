"""numba kernels of the seeded grow: a competitive Dijkstra front on the voxel grid.

Every seed is a source at distance 0 carrying its label; a voxel takes the label of the source
with the cheapest path to it (Slicer's FastGrowCut is the special case with only the
intensity-difference term).  The cost of the step ``p → q`` for the label ``l`` that ``p``
carries is::

    step_len(p, q) * (w_edge * |I_p - I_q| + w_len + cost_l(q))        (sum form, GrowCut)

or, in the minimax form (a watershed flood), the highest ``relief(q) + cost_l(q)`` on the path.
``cost_l(q)`` comes from per-label tables ``(F, B)`` indexed by the voxel's ``F`` feature bins
(:mod:`.grow_features`: 0 inside the object's intensity bands, +inf outside, so an object
cannot claim a voxel unlike its seeds).  Costs depend on the label, which is why the heap holds
voxels with their tentative label rather than one distance per (voxel, label).

The heap is an indexed binary min-heap (one slot per voxel, decrease-key), so memory is four
arrays of N and the same state serves a first grow (all distances infinite) and a re-grow after
added strokes (old distances kept, only the new seeds pushed).  Work is done in slices of
``max_pops`` pops so the caller can report progress and honour ``cancel`` between them.

Arrays are flat (C order) over a 3D grid ``(A, B, C)``; a 2D image is ``(1, H, W)``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

LOCKED = np.uint8(0)   # voxel not grown into (outside the mask, or kept from existing labels)
FREE = np.uint8(1)     # voxel the front may claim
SEED = np.uint8(2)     # seed voxel: distance 0, label fixed


@njit(cache=True, inline="always")
def _less(dist, heap, i, j):
    return dist[heap[i]] < dist[heap[j]]


@njit(cache=True)
def _sift_up(heap, pos, dist, i):
    while i > 0:
        parent = (i - 1) >> 1
        if not _less(dist, heap, i, parent):
            break
        a = heap[i]
        b = heap[parent]
        heap[i] = b
        heap[parent] = a
        pos[b] = i
        pos[a] = parent
        i = parent


@njit(cache=True)
def _sift_down(heap, pos, dist, i, size):
    while True:
        left = 2 * i + 1
        if left >= size:
            break
        small = left
        right = left + 1
        if right < size and _less(dist, heap, right, left):
            small = right
        if not _less(dist, heap, small, i):
            break
        a = heap[i]
        b = heap[small]
        heap[i] = b
        heap[small] = a
        pos[b] = i
        pos[a] = small
        i = small


@njit(cache=True)
def heap_push(heap, pos, dist, size, v):
    """Insert voxel ``v`` (or move it up after its distance fell); return the new size."""
    i = pos[v]
    if i < 0:
        heap[size] = v
        pos[v] = size
        i = size
        size += 1
    _sift_up(heap, pos, dist, i)
    return size


@njit(cache=True)
def heap_pop(heap, pos, dist, size):
    """Remove the nearest voxel; return (voxel, new size)."""
    v = heap[0]
    size -= 1
    pos[v] = -1
    if size > 0:
        last = heap[size]
        heap[0] = last
        pos[last] = 0
        _sift_down(heap, pos, dist, 0, size)
    return v, size


@njit(cache=True)
def push_seeds(heap, pos, dist, size, seed_index):
    """Push the seed voxels (their ``dist`` already 0); return the new heap size."""
    for k in range(seed_index.shape[0]):
        size = heap_push(heap, pos, dist, size, seed_index[k])
    return size


@njit(cache=True, inline="always")
def _label_cost(bins, tables, lab, v):
    s = 0.0
    for f in range(bins.shape[0]):
        s -= tables[lab, f, bins[f, v]]
    return s


@njit(cache=True)
def grow_front(shape, steps, image, relief, bins, tables, state, dist, label, heap, pos, size,
               w_edge, w_len, minimax, max_pops):
    """Run the front for at most ``max_pops`` pops; return (new heap size, pops done).

    ``label`` holds label indices (0..K-1, -1 unknown) into ``tables``; ``state`` is LOCKED /
    FREE / SEED per voxel; ``steps`` are the step lengths along the three axes (spacing / min
    spacing).  With ``minimax`` the cost of a path is the highest ``relief[q] + cost_l(q)`` on it
    (a watershed flood) plus ``w_len`` per unit length; otherwise it is the sum over its steps
    of ``step * (w_edge * |I_p - I_q| + w_len + cost_l(q) + relief[q])``.  ``cost_l(q) = -Σ_f
    tables[l, f, bins[f, q]]``; an infinite cost keeps label ``l`` out of ``q``.  ``relief`` may
    be a single value (then unused in the sum form).
    """
    A, B, C = shape[0], shape[1], shape[2]
    strides = (B * C, C, 1)
    done = 0
    per_voxel = relief.shape[0] == state.shape[0]
    while size > 0 and done < max_pops:
        p, size = heap_pop(heap, pos, dist, size)
        done += 1
        lp = label[p]
        dp = dist[p]
        a = p // (B * C)
        b = (p // C) % B
        c = p % C
        # the minimax flood has no intensity term: its callers pass a 1-element image, so
        # reading image[p] there read past the array (a segfault once in CI)
        ip = image[p] if not minimax else 0.0
        for axis in range(3):
            coord = a if axis == 0 else (b if axis == 1 else c)
            extent = A if axis == 0 else (B if axis == 1 else C)
            for sgn in (-1, 1):
                nc = coord + sgn
                if nc < 0 or nc >= extent:
                    continue
                q = p + sgn * strides[axis]
                if state[q] != FREE:
                    continue
                u = _label_cost(bins, tables, lp, q)
                if minimax:
                    nd = max(dp, relief[q] + u) + steps[axis] * w_len
                else:
                    if per_voxel:  # the relief adds to the step cost too
                        u += relief[q]
                    nd = dp + steps[axis] * (w_edge * abs(ip - image[q]) + w_len + u)
                if nd < dist[q]:
                    dist[q] = nd
                    label[q] = lp
                    size = heap_push(heap, pos, dist, size, q)
    return size, done


def neighbour_offsets(spacing, connectivity=26):
    """(offsets ``(M, 3)`` int64, step lengths ``(M,)`` in units of the finest spacing).

    ``connectivity`` 6 (faces), 18 (+ edges) or 26 (+ corners; Slicer's FastGrowCut uses 26):
    diagonal steps let a front follow thin oblique structures (a grey-matter ribbon, a vessel)
    that a 6-connected path only reaches in staircases, each stair paying |ΔI| again.
    """
    sp = np.asarray(spacing, float)
    sp = sp / sp.min()
    offs = [(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)
            if 0 < abs(i) + abs(j) + abs(k) <= {6: 1, 18: 2, 26: 3}[connectivity]]
    offs = np.array(offs, np.int64)
    return offs, np.sqrt(((offs * sp) ** 2).sum(axis=1))


@njit(cache=True)
def grow_front_mixed(shape, offsets, lengths, image, relief, bins, tables, state, dist, ridge,
                     label, heap, pos, size, alpha, max_pops):
    """The ``"adaptive"`` front: path cost = highest relief crossed + ``alpha`` · path sum.

    ``ridge[v]`` holds the highest ``relief`` on the best path to ``v`` found so far and
    ``dist[v]`` its full cost, so the cost of stepping ``p → q`` (one of ``offsets``, of length
    ``lengths[k]``) with the label ``l`` of ``p`` is ``dist[p] + max(0, relief[q] - ridge[p])
    + alpha · length · (|I_p - I_q| + cost_l(q))``: a watershed flood (fronts wait at ridges)
    whose ties inside a basin are broken by the GrowCut path over intensity differences and
    the per-object model cost (``tables`` as in :func:`grow_front`, soft costs ≥ 0).
    Non-decreasing along a path, so the front is a Dijkstra front like the others.  Returns
    (new heap size, pops done).
    """
    A, B, C = shape[0], shape[1], shape[2]
    done = 0
    n_off = offsets.shape[0]
    while size > 0 and done < max_pops:
        p, size = heap_pop(heap, pos, dist, size)
        done += 1
        lp = label[p]
        dp = dist[p]
        rp = ridge[p]
        a = p // (B * C)
        b = (p // C) % B
        c = p % C
        ip = image[p]
        for k in range(n_off):
            na = a + offsets[k, 0]
            nb = b + offsets[k, 1]
            nc = c + offsets[k, 2]
            if na < 0 or na >= A or nb < 0 or nb >= B or nc < 0 or nc >= C:
                continue
            q = (na * B + nb) * C + nc
            if state[q] != FREE:
                continue
            u = _label_cost(bins, tables, lp, q)
            rq = relief[q]
            climb = rq - rp if rq > rp else 0.0
            nd = dp + climb + alpha * lengths[k] * (abs(ip - image[q]) + u)
            if nd < dist[q]:
                dist[q] = nd
                ridge[q] = rq if rq > rp else rp
                label[q] = lp
                size = heap_push(heap, pos, dist, size, q)
    return size, done
