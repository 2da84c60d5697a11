"""``necks._flood`` (the neck split's h-dynamics flood) with its union–find kept per basin
instead of per voxel, for the chunked neck split's component boxes.

``necks._flood`` names a basin by its root voxel and keeps ``parent``, ``size`` and ``group``
as int32 arrays over every voxel (16 B per voxel), although only root voxels ever use them.
Here ``basin[i]`` holds a basin number (0.. in the order the basins start) and the three
arrays are indexed by it, grown as basins start (``root_voxel[k]`` is basin k's root voxel):
4 B per voxel plus 16 B per basin.  Nothing in the flood compares two basins' names except for
equality (the deeper one is found by the root voxels' distance; ties keep the first met), so
the renaming is a bijection and the flood, the pieces and their groups are the same — checked
against ``necks._flood`` in tests/segmentation/test_chunked_ccl.py.  A component box then holds
~13 B per voxel (``lab`` 1, the distance 4, the order ≤ 4, ``basin`` 4) instead of ~25.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _find(parent, k):
    while parent[k] != k:
        parent[k] = parent[parent[k]]
        k = parent[k]
    return k


@njit(cache=True, nogil=True)
def _grow(a, n):
    out = np.empty(max(2 * a.shape[0], n), a.dtype)
    out[:a.shape[0]] = a
    return out


@njit(cache=True, nogil=True)
def flood(lab, dist, order, depth, min_voxels, basin):
    """``necks._flood`` with per-basin arrays: ``basin`` (int32, one per voxel, -1 = not
    flooded) receives each voxel's basin number.  Returns ``(root_voxel, parent, size,
    group, n)``: per basin its root voxel (flat index), union–find parent (a basin that joined
    another), size and group (basins that met at all); ``n`` basins (the arrays may be
    longer)."""
    A, B, C = lab.shape
    BC = B * C
    cap = 64
    root_voxel = np.empty(cap, np.int32)
    parent = np.empty(cap, np.int32)
    size = np.empty(cap, np.int32)
    group = np.empty(cap, np.int32)
    n = 0
    flat_dist = dist.ravel()
    for t in range(order.shape[0]):
        i = order[t]
        a = i // BC
        b = (i // C) % B
        c = i % C
        v = lab[a, b, c]
        d = dist[a, b, c]
        best = -1  # the first basin met (merges go into it)
        steep = -1  # the flooded neighbour of the largest distance: the voxel joins its basin
        steep_d = -1.0
        for da in range(-1, 2):
            aa = a + da
            if aa < 0 or aa >= A:
                continue
            for db in range(-1, 2):
                bb = b + db
                if bb < 0 or bb >= B:
                    continue
                for dc in range(-1, 2):
                    cc = c + dc
                    if cc < 0 or cc >= C or (da == 0 and db == 0 and dc == 0):
                        continue
                    if lab[aa, bb, cc] != v:
                        continue
                    j = (aa * B + bb) * C + cc
                    if basin[j] < 0:
                        continue
                    if dist[aa, bb, cc] > steep_d:
                        steep_d = dist[aa, bb, cc]
                        steep = j
                    r = _find(parent, basin[j])
                    if best < 0:
                        best = r
                        continue
                    if r == best:
                        continue
                    # two basins meet at level d: the lower one joins when shallow or small
                    if flat_dist[root_voxel[best]] >= flat_dist[root_voxel[r]]:
                        hi, lo = best, r
                    else:
                        hi, lo = r, best
                    ghi, glo = _find(group, hi), _find(group, lo)
                    if ghi != glo:
                        group[glo] = ghi
                    if flat_dist[root_voxel[lo]] - d < depth or size[lo] < min_voxels:
                        parent[lo] = hi
                        size[hi] += size[lo]
                    best = hi
        if best >= 0:
            best = _find(parent, basin[steep])
        if best < 0:
            if n == root_voxel.shape[0]:
                root_voxel = _grow(root_voxel, n + 1)
                parent = _grow(parent, n + 1)
                size = _grow(size, n + 1)
                group = _grow(group, n + 1)
            root_voxel[n] = i
            parent[n] = n
            group[n] = n
            size[n] = 1
            basin[i] = n
            n += 1
        else:
            basin[i] = best
            size[best] += 1
    return root_voxel, parent, size, group, n


@njit(cache=True, nogil=True)
def _roots(parent, n):
    """The basins that joined no other (``necks._is_root``'s roots), as basin numbers."""
    m = 0
    for k in range(n):
        if parent[k] == k:
            m += 1
    out = np.empty(m, np.int64)
    m = 0
    for k in range(n):
        if parent[k] == k:
            out[m] = k
            m += 1
    return out


@njit(cache=True, nogil=True)
def relabel(basin, parent, new_id):
    """In place: ``basin[i]`` becomes ``new_id`` of voxel i's final basin (0 if not flooded),
    as ``necks._relabel`` writes it."""
    for i in range(basin.shape[0]):
        k = basin[i]
        basin[i] = 0 if k < 0 else new_id[_find(parent, k)]


def pieces(root_voxel, parent, size, group, n):
    """The final basins as ``split_necks`` takes them from ``necks._is_root``: ``(roots,
    root voxels, group voxels, sizes)`` in the raster order of the root voxels (``roots``:
    their basin numbers)."""
    roots = _roots(parent, n)
    roots = roots[np.argsort(root_voxel[roots], kind="stable")]
    grp = np.array([root_voxel[_find(group, int(k))] for k in roots], np.int64)
    return roots, root_voxel[roots].astype(np.int64), grp, size[roots].astype(np.int64)
