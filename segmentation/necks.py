"""Phase 1.6 (after the epsilon split), ours: objects cut where they narrow, and the inner
background.

Intensity classes put touching organs of similar intensity (liver, spleen, kidneys, muscle on
a CT) into one connected object; the epsilon split only separates far-apart parts.
:func:`split_necks` cuts each object at its thin necks: a seeded watershed of the negated
Euclidean distance transform (in mm), seeded at the distance maxima that stand at least
``depth_mm`` above the saddle to any higher maximum (h-maxima), so two balls that touch through
a neck narrower than their radii by ``depth_mm`` become two objects, while a plain ellipsoid
stays whole.  Both steps are numba kernels: a two-pass 26-neighbour chamfer distance (in mm)
and a one-pass flooding with union–find in which a basin joins its neighbour where they meet
unless its peak stands ``depth_mm`` above the meeting level (the h-dynamics rule: it gives the
pieces of h-maxima markers plus a watershed, O(N) after a counting sort; skimage's
``h_maxima`` + ``watershed`` took 4.7 s on the 370 k-voxel shared CT).  Pieces under
``min_voxels`` when they meet a neighbour join it.

:func:`inner_background` tells the lungs from the air outside the body: parts of the background
cluster that do not reach the image border become a cluster of their own.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy import ndimage as ndi

from .errors import Cancelled, SegmentationError


# the 13 neighbours before a voxel in raster order (after it: their negatives)
_BEFORE = np.array([(da, db, dc) for da in (-1, 0, 1) for db in (-1, 0, 1) for dc in (-1, 0, 1)
                    if (da, db, dc) < (0, 0, 0)], np.int64)


@njit(cache=True, nogil=True)
def _chamfer(lab, sp, out):
    """Chamfer distance (mm, 26 neighbours, two passes) from each voxel of an object to the
    nearest voxel of another ID (0 included); the image border is not a boundary.  A voxel
    with a differently labelled 6-neighbour gets half the finest spacing."""
    A, B, C = lab.shape
    half = 0.5 * min(sp[0], min(sp[1], sp[2]))
    w = np.empty((3, 3, 3))
    for da in range(3):
        for db in range(3):
            for dc in range(3):
                w[da, db, dc] = np.sqrt(((da - 1) * sp[0]) ** 2 + ((db - 1) * sp[1]) ** 2
                                        + ((dc - 1) * sp[2]) ** 2)
    for a in range(A):
        for b in range(B):
            for c in range(C):
                v = lab[a, b, c]
                if v == 0:
                    out[a, b, c] = 0.0
                    continue
                edge = ((a > 0 and lab[a - 1, b, c] != v) or (a < A - 1 and lab[a + 1, b, c] != v)
                        or (b > 0 and lab[a, b - 1, c] != v) or (b < B - 1 and lab[a, b + 1, c] != v)
                        or (c > 0 and lab[a, b, c - 1] != v) or (c < C - 1 and lab[a, b, c + 1] != v))
                out[a, b, c] = half if edge else 1e30
    for sweep in range(2):
        sign = 1 if sweep == 0 else -1
        for ia in range(A):
            a = ia if sign == 1 else A - 1 - ia
            for ib in range(B):
                b = ib if sign == 1 else B - 1 - ib
                for ic in range(C):
                    c = ic if sign == 1 else C - 1 - ic
                    d = out[a, b, c]
                    if d <= half:
                        continue
                    v = lab[a, b, c]
                    for t in range(13):  # the neighbours this sweep has already visited
                        aa = a + sign * _BEFORE[t, 0]
                        bb = b + sign * _BEFORE[t, 1]
                        cc = c + sign * _BEFORE[t, 2]
                        if aa < 0 or aa >= A or bb < 0 or bb >= B or cc < 0 or cc >= C:
                            continue
                        if lab[aa, bb, cc] != v:
                            continue
                        e = out[aa, bb, cc] + w[_BEFORE[t, 0] + 1, _BEFORE[t, 1] + 1,
                                                _BEFORE[t, 2] + 1]
                        if e < d:
                            d = e
                    out[a, b, c] = d


@njit(cache=True, nogil=True)
def _find(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@njit(cache=True, nogil=True)
def _grow(a, n):
    out = np.empty(max(2 * a.shape[0], n), a.dtype)
    out[:a.shape[0]] = a
    return out


@njit(cache=True, nogil=True)
def flood(lab, dist, order, depth, min_voxels, basin):
    """The h-dynamics watershed: voxels in decreasing distance; a voxel with no flooded
    neighbour of its ID starts a basin (its root, the deepest voxel); where basins meet, the one
    whose peak stands less than ``depth`` above the meeting level — or that holds fewer than
    ``min_voxels`` voxels — joins the other.  ``group`` joins basins that met at all.

    ``basin`` (int32, one per voxel, -1 = not flooded) receives each voxel's basin number
    (0.. in the order the basins start); the union–find is kept per basin, not per voxel, so
    the flood holds 4 B per voxel plus 16 B per basin.  Returns ``(root_voxel, parent, size,
    group, n)``: per basin its root voxel (flat index), union–find parent (a basin that joined
    another), size and group; ``n`` basins (the arrays may be longer)."""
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
    """The basins that joined no other, as basin numbers."""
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
    """In place: ``basin[i]`` becomes ``new_id`` of voxel i's final basin (0 if not
    flooded)."""
    for i in range(basin.shape[0]):
        k = basin[i]
        basin[i] = 0 if k < 0 else new_id[_find(parent, k)]


def pieces(root_voxel, parent, size, group, n):
    """The final basins: ``(roots, root voxels, group voxels, sizes)`` in the raster order of
    the root voxels (``roots``: their basin numbers; a group is named by its root's root
    voxel)."""
    roots = _roots(parent, n)
    roots = roots[np.argsort(root_voxel[roots], kind="stable")]
    grp = np.array([root_voxel[_find(group, int(k))] for k in roots], np.int64)
    return roots, root_voxel[roots].astype(np.int64), grp, size[roots].astype(np.int64)


@njit(cache=True, nogil=True)
def _order(lab, dist, step):
    """Voxel indices of the objects in decreasing distance: a counting sort on bins of
    ``step`` mm (int32, no N-sized int64 temporaries)."""
    flat_l = lab.ravel()
    flat_d = dist.ravel()
    top = 0
    n_fg = 0
    for i in range(flat_l.shape[0]):
        if flat_l[i] > 0:
            n_fg += 1
            q = int(flat_d[i] / step)
            if q > top:
                top = q
    count = np.zeros(top + 2, np.int64)
    for i in range(flat_l.shape[0]):
        if flat_l[i] > 0:
            count[top - int(flat_d[i] / step) + 1] += 1
    for b in range(1, top + 2):
        count[b] += count[b - 1]
    order = np.empty(n_fg, np.int32)
    for i in range(flat_l.shape[0]):
        if flat_l[i] > 0:
            b = top - int(flat_d[i] / step)
            order[count[b]] = i
            count[b] += 1
    return order


def split_necks(labels, *, spacing, depth_mm: float = 3.0, min_voxels: int = 20,
                cancel=None):
    """Cut every non-zero object of ``labels`` at its thin necks.

    Returns ``(new_labels, source, created)``: ``source[new_id]`` is the ID the object came from
    (IDs 0..max keep their number; new pieces get IDs above it), ``created`` how many were added.
    The labels are uint8, or uint16 above 255 IDs.  Parts of one ID that never touch (the
    epsilon split's groups) stay one object unless a part itself has a neck.

    >>> lab = np.zeros((40, 20, 20), np.uint8)
    >>> g = np.ogrid[:40, :20, :20]
    >>> for cx in (10, 27):
    ...     lab[(g[0] - cx) ** 2 + (g[1] - 10) ** 2 + (g[2] - 10) ** 2 <= 81] = 1
    >>> new, source, created = split_necks(lab, spacing=(1, 1, 1), depth_mm=2)
    >>> created, source.tolist()
    (1, [0, 1, 1])
    """
    lab_in = np.asarray(labels)
    shape3 = (1,) * (3 - lab_in.ndim) + lab_in.shape
    sp = np.array((1.0,) * (3 - lab_in.ndim) + tuple(float(s) for s in spacing))
    lab = np.ascontiguousarray(lab_in).reshape(shape3)
    n_ids = int(lab.max(initial=0)) + 1
    dist = np.empty(shape3, np.float32)
    _chamfer(lab, sp, dist)
    order = _order(lab, dist, depth_mm / 8.0)
    n = lab.size
    if n >= 2**31:
        raise SegmentationError(f"split_necks: {n} voxels is more than int32 indices hold; "
                                "segment a crop or set necks=False")
    basin = np.full(n, -1, np.int32)
    root_voxel, parent, size, group, n_basins = flood(lab, dist, order, float(depth_mm),
                                                      int(min_voxels), basin)
    if cancel is not None and cancel():
        raise Cancelled("segmentation cancelled during the neck split")
    del order, dist
    roots, root_flat, grp, sizes = pieces(root_voxel, parent, size, group, n_basins)
    obj = lab.ravel()[root_flat].astype(np.int64)
    # per (object, group of pieces that met) the largest piece keeps the object's ID
    keyed = np.lexsort((-sizes, grp, obj))
    new_ids = np.zeros(len(roots), np.int64)
    source = list(range(n_ids))
    seen = set()
    for t in keyed:
        key = (int(obj[t]), int(grp[t]))
        if key not in seen or len(source) >= 65535:  # out of IDs: the piece stays with it
            seen.add(key)
            new_ids[t] = obj[t]
        else:
            new_ids[t] = len(source)
            source.append(int(obj[t]))
    new_id = np.zeros(max(n_basins, 1), np.int32)  # basin number → new ID
    new_id[roots] = new_ids
    relabel(basin, parent, new_id)
    out = basin.astype(np.uint16 if len(source) > 256 else np.uint8)
    del basin
    return out.reshape(lab_in.shape), np.array(source, np.int64), len(source) - n_ids


def inner_background(labels, background: int, *, min_voxels: int, invalid: int | None = None):
    """Voxels of cluster ``background`` in 6-connected parts that reach at most one face of the
    image box and no ``invalid`` voxel (outside the mask), holding ≥ ``min_voxels`` voxels.

    The air around a body reaches the box on several faces; the lungs of a crop cut through
    the chest reach one (the cut plane), bowel gas none.
    """
    mine = labels == background
    if not mine.any():
        return mine
    comp, n = ndi.label(mine)
    if n == 0:
        return mine
    faces = np.zeros(n + 1, np.int64)
    for ax in range(labels.ndim):
        for end in (0, -1):
            touched = np.zeros(n + 1, bool)
            touched[np.unique(np.take(comp, end, axis=ax))] = True
            faces += touched
    outer = faces >= 2
    if invalid is not None:
        near = ndi.binary_dilation(labels == invalid)
        outer[np.unique(comp[near & mine])] = True
    sizes = np.bincount(comp.ravel(), minlength=n + 1)
    inner = ~outer & (sizes >= min_voxels)
    inner[0] = False
    return inner[comp]
