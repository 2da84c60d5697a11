"""Numba kernels of the chunked split: one block's components of every ID at once, and the
component pairs that touch across a block boundary plane.

:func:`label_ids` replaces one ``scipy.ndimage.label`` per ID followed by the per-component
bookkeeping (sizes, boxes, first voxels: a ``bincount``, ``find_objects``, ``flatnonzero``
and ``minimum.at`` over the block per ID) with one two-pass union–find over the block that
returns the local numbers and every component's statistics together.  Components are the same
as ``ndimage.label(ids == c, structure)``'s for each non-zero ID ``c`` (26- or 6-connectivity);
they are numbered in the raster order of their first voxel.

:func:`plane_pairs` finds the pairs of component numbers adjacent across one block boundary
plane at the in-plane offsets the connectivity allows (9 for 26-connectivity, 1 for 6), skipping
a pair equal to the one found just before at the same offset (a component meets its neighbour
along runs of voxels), so the list the caller deduplicates is short.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..necks import _find  # the union–find root, with path halving

# the neighbours before a voxel in raster order: 13 of the 26, 3 of the 6
_BEFORE_26 = np.array([(da, db, dc) for da in (-1, 0, 1) for db in (-1, 0, 1)
                       for dc in (-1, 0, 1) if (da, db, dc) < (0, 0, 0)], np.int64)
_BEFORE_6 = np.array([(-1, 0, 0), (0, -1, 0), (0, 0, -1)], np.int64)


@njit(cache=True, nogil=True)
def _label(ids, before, out, parent):
    """First pass: provisional numbers in ``out`` (0 where ``ids`` is 0), equivalences in
    ``parent`` (each root the smallest number of its tree); returns how many were made."""
    A, B, C = ids.shape
    n = 0
    for a in range(A):
        for b in range(B):
            for c in range(C):
                v = ids[a, b, c]
                if v == 0:
                    out[a, b, c] = 0
                    continue
                r = 0
                for t in range(before.shape[0]):
                    aa = a + before[t, 0]
                    bb = b + before[t, 1]
                    cc = c + before[t, 2]
                    if aa < 0 or bb < 0 or cc < 0 or bb >= B or cc >= C:
                        continue
                    if ids[aa, bb, cc] != v:
                        continue
                    q = _find(parent, out[aa, bb, cc])
                    if r == 0:
                        r = q
                    elif q != r:
                        if q < r:
                            parent[r] = q
                            r = q
                        else:
                            parent[q] = r
                if r == 0:
                    n += 1
                    parent[n] = n
                    r = n
                out[a, b, c] = r
    return n


@njit(cache=True, nogil=True)
def _resolve(ids, out, parent, n_prov):
    """Second pass: final numbers 1.. in the raster order of the components' first voxels
    (a root is the number its first voxel made, and numbers were made in raster order), and
    per component its ID, size, box (lo, hi exclusive) and first voxel's flat index."""
    final = np.zeros(n_prov + 1, np.int32)
    n = 0
    for i in range(1, n_prov + 1):
        r = _find(parent, i)
        if r == i:
            n += 1
            final[i] = n
        else:
            final[i] = final[r]
    cid = np.zeros(n, np.int64)
    size = np.zeros(n, np.int64)
    lo = np.empty((n, 3), np.int64)
    hi = np.empty((n, 3), np.int64)
    first = np.full(n, -1, np.int64)
    A, B, C = ids.shape
    for a in range(A):
        for b in range(B):
            for c in range(C):
                p = out[a, b, c]
                if p == 0:
                    continue
                k = final[p]
                out[a, b, c] = k
                k -= 1
                if first[k] < 0:
                    first[k] = (a * B + b) * C + c
                    cid[k] = ids[a, b, c]
                    lo[k, 0] = a
                    lo[k, 1] = b
                    lo[k, 2] = c
                    hi[k, 0] = a
                    hi[k, 1] = b
                    hi[k, 2] = c
                else:
                    # a is non-decreasing in raster order: lo[k, 0] is the first voxel's
                    if b < lo[k, 1]:
                        lo[k, 1] = b
                    if c < lo[k, 2]:
                        lo[k, 2] = c
                    if a > hi[k, 0]:
                        hi[k, 0] = a
                    if b > hi[k, 1]:
                        hi[k, 1] = b
                    if c > hi[k, 2]:
                        hi[k, 2] = c
                size[k] += 1
    return cid, size, lo, hi + 1, first


def label_ids(ids, connectivity: int = 26):
    """The components of every non-zero ID of the 3D block ``ids`` (voxels of one component
    share an ID and are 26- or 6-connected).

    Returns ``(local, cid, size, lo, hi, first)``: ``local`` int32 numbers (0 where ``ids``
    is 0; 1.. in the raster order of the components' first voxels) and per component (row
    ``number - 1``) its ID, voxel count, bounding box ``lo:hi`` and first voxel's flat index
    in the block.
    """
    ids = np.ascontiguousarray(ids)
    if ids.ndim != 3:
        raise ValueError(f"label_ids: expected a 3D block, got shape {ids.shape}")
    before = {26: _BEFORE_26, 6: _BEFORE_6}[connectivity]
    local = np.empty(ids.shape, np.int32)
    parent = np.empty(ids.size + 1, np.int32)
    n_prov = _label(ids, before, local, parent)
    cid, size, lo, hi, first = _resolve(ids, local, parent, n_prov)
    return local, cid, size, lo, hi, first


@njit(cache=True, nogil=True)
def _plane_pairs(u, v, base_u, base_v, row, col, offsets, out):
    """Pairs (base_u + row[y] + col[z] + u[y, z], base_v + row[y'] + col[z'] + v[y', z'])
    for every in-plane offset (y' - y, z' - z) where both numbers are non-zero, a pair equal
    to the previous one found at that offset skipped.  Counts them only when ``out`` has no
    rows; returns how many."""
    n1, n2 = u.shape
    write = out.shape[0] > 0
    m = 0
    for t in range(offsets.shape[0]):
        d1 = offsets[t, 0]
        d2 = offsets[t, 1]
        last_u = -1
        last_v = -1
        for y in range(max(0, -d1), min(n1, n1 - d1)):
            for z in range(max(0, -d2), min(n2, n2 - d2)):
                a = u[y, z]
                if a == 0:
                    continue
                b = v[y + d1, z + d2]
                if b == 0:
                    continue
                ga = base_u + row[y] + col[z] + a
                gb = base_v + row[y + d1] + col[z + d2] + b
                if ga == last_u and gb == last_v:
                    continue
                last_u = ga
                last_v = gb
                if write:
                    out[m, 0] = ga
                    out[m, 1] = gb
                m += 1
    return m


def plane_pairs(u, v, base_u, base_v, row, col, offsets):
    """Unique pairs of global numbers adjacent across a block boundary plane.

    ``u``, ``v``: the local numbers on either side (2D, 0 = none); a position (y, z)'s global
    number is ``base + row[y] + col[z] + local`` (``base_u``/``base_v``: the side's block
    offset along the plane's normal, ``row``/``col``: the in-plane blocks' offsets, int64);
    ``offsets``: the in-plane offsets (k, 2).  Returns an (m, 2) int64 array, sorted, without
    repeats.  Two passes (count, then fill), so nothing is allocated per position.
    """
    u = np.ascontiguousarray(u, np.int32)
    v = np.ascontiguousarray(v, np.int32)
    row = np.ascontiguousarray(row, np.int64)
    col = np.ascontiguousarray(col, np.int64)
    offs = np.ascontiguousarray(offsets, np.int64).reshape(-1, 2)
    args = (u, v, np.int64(base_u), np.int64(base_v), row, col, offs)
    m = _plane_pairs(*args, np.zeros((0, 2), np.int64))
    if not m:
        return np.zeros((0, 2), np.int64)
    out = np.empty((m, 2), np.int64)
    _plane_pairs(*args, out)
    return np.unique(out, axis=0)


def runs_by_key(keys):
    """``[(key, indices), ...]`` for each distinct value of the 1D integer array ``keys``, in
    increasing key order, each ``indices`` increasing: one sort instead of one comparison of
    the whole array per key (the rows of a component table per block)."""
    keys = np.asarray(keys)
    order = np.argsort(keys, kind="stable")
    sorted_keys = keys[order]
    cuts = np.flatnonzero(np.diff(sorted_keys)) + 1
    starts = np.concatenate([[0], cuts]) if len(keys) else np.zeros(0, np.int64)
    ends = np.concatenate([cuts, [len(keys)]]) if len(keys) else np.zeros(0, np.int64)
    return [(sorted_keys[a].item(), order[a:b]) for a, b in zip(starts, ends)]
