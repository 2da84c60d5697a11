"""Fill between slices: objects drawn on a few slices become 3D objects by morphological contour
interpolation (Albu, Beugeling & Laidlaw 2008, "A morphology-based approach for interslice
interpolation of anatomical slices from volumetric images", IEEE TBME 55(8); the method of ITK's
MorphologicalContourInterpolator, which Slicer's Fill between slices runs).

Between two drawn slices A and B of one object, the regions are paired (regions that overlap
belong together; what is left is paired by nearest centroid, and a region with no partner
shrinks to its centroid), and the slice half-way gets the morphological median of each pair —
the voxels nearer to A ∩ B than to the outside of A ∪ B (Serra's median, here with Euclidean
distance transforms instead of iterated cross-shaped dilations).  A pair is first aligned on
its centroids when that makes the two overlap more (Albu's heuristic alignment, so a region
that moves sideways keeps its shape), and the median moved half-way back.
The two halves are filled the same way, recursively, until every slice between is set.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi

from . import _validate as v


def _shift(mask: np.ndarray, d) -> np.ndarray:
    """``mask`` moved by the integer offset ``d`` (what leaves the slice is dropped)."""
    out = np.zeros_like(mask)
    src, dst = [], []
    for n, k in zip(mask.shape, d):
        k = int(k)
        src.append(slice(max(0, -k), min(n, n - k)))
        dst.append(slice(max(0, k), min(n, n + k)))
    if all(s.start < s.stop for s in src):
        out[tuple(dst)] = mask[tuple(src)]
    return out


def _centroid(mask: np.ndarray) -> np.ndarray:
    return np.argwhere(mask).mean(axis=0)


def _median(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The morphological median of two overlapping 2D regions, computed in their box."""
    union = a | b
    box = v.bbox(union, 1)
    inter, uni = (a & b)[box], union[box]
    to_inter = ndi.distance_transform_edt(~inter)
    to_outside = ndi.distance_transform_edt(uni)
    out = np.zeros_like(a)
    out[box] = uni & (to_inter <= to_outside)
    return out


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.count_nonzero(a | b)
    return np.count_nonzero(a & b) / union if union else 0.0


def _pair_median(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The median of one pair of regions.  When moving ``b`` onto ``a``'s centroid makes them
    overlap more (Albu's heuristic alignment: a region that moves sideways keeps its shape) the
    median is taken aligned and moved back half-way; a region that turns in place (its
    centroid wanders with its shape) is better left where it is."""
    d = np.rint(_centroid(a) - _centroid(b)).astype(int)
    moved = _shift(b, d)
    if d.any() and _iou(a, moved) > _iou(a, b):
        return _shift(_median(a, moved), np.rint(-d / 2.0).astype(int))
    return _median(a, b) if (a & b).any() else _shift(a, np.rint(-d / 2.0).astype(int))


def _point(shape, centre) -> np.ndarray:
    p = np.zeros(shape, bool)
    p[tuple(np.clip(np.rint(centre).astype(int), 0, np.asarray(shape) - 1))] = True
    return p


def _pairs(a: np.ndarray, b: np.ndarray):
    """Corresponding (region of a, region of b) masks: overlapping regions grouped, the rest
    paired by nearest centroid, a region without partner paired with its own centroid."""
    la, na = ndi.label(a)
    lb, nb = ndi.label(b)
    # union-find over the regions of both slices (a's 1..na, b's na+1..na+nb) joined by overlap
    parent = list(range(na + nb + 1))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    both = (la > 0) & (lb > 0)
    for i, j in set(zip(la[both].tolist(), lb[both].tolist())):
        parent[find(i)] = find(na + j)
    groups: dict[int, list[int]] = {}
    for r in range(1, na + nb + 1):
        groups.setdefault(find(r), []).append(r)
    lone_a, lone_b, out = [], [], []
    for members in groups.values():
        ga = np.isin(la, [m for m in members if m <= na])
        gb = np.isin(lb, [m - na for m in members if m > na])
        if ga.any() and gb.any():
            out.append((ga, gb))
        else:
            (lone_a if ga.any() else lone_b).append(ga if ga.any() else gb)
    while lone_a and lone_b:   # nearest centroids first
        ca = [_centroid(m) for m in lone_a]
        cb = [_centroid(m) for m in lone_b]
        dist = np.array([[np.sum((p - q) ** 2) for q in cb] for p in ca])
        i, j = np.unravel_index(np.argmin(dist), dist.shape)
        out.append((lone_a.pop(i), lone_b.pop(j)))
    out += [(m, _point(m.shape, _centroid(m))) for m in lone_a]
    out += [(_point(m.shape, _centroid(m)), m) for m in lone_b]
    return out


def _between(vol: np.ndarray, a: np.ndarray, b: np.ndarray, i: int, j: int) -> None:
    """Fill slices i+1 … j-1 of ``vol`` between region sets ``a`` (slice i) and ``b`` (slice j)."""
    if j - i < 2:
        return
    m = (i + j) // 2
    mid = np.zeros_like(a)
    for pa, pb in _pairs(a, b):
        mid |= _pair_median(pa, pb)
    vol[m] |= mid
    _between(vol, a, mid, i, m)
    _between(vol, mid, b, m, j)


def _gaps(obj: np.ndarray, axis: int) -> int:
    """Empty slices inside the object's extent along ``axis``."""
    drawn = obj.any(axis=tuple(a for a in range(obj.ndim) if a != axis))
    hit = np.flatnonzero(drawn)
    return 0 if hit.size == 0 else int((~drawn[hit[0]:hit[-1] + 1]).sum())


def choose_axis(obj: np.ndarray) -> int | None:
    """The axis along which the object was drawn on separate slices: the one with the most empty
    slices inside its extent (None when it has none on any axis)."""
    gaps = [_gaps(obj, ax) for ax in range(obj.ndim)]
    return None if max(gaps) == 0 else int(np.argmax(gaps))


def interpolate_mask(obj: np.ndarray, axis: int) -> np.ndarray:
    """The object's mask with every empty slice between two drawn slices along ``axis`` filled."""
    vol = np.moveaxis(obj.copy(), axis, 0)
    if vol.ndim == 2:                    # 2D labels: rows are the "slices" (1D regions)
        vol = vol[:, None, :]
    drawn = np.flatnonzero(vol.any(axis=(1, 2)))
    box = v.bbox(vol.any(axis=0), 1)
    for i, j in zip(drawn[:-1], drawn[1:]):
        sub = vol[:, box[0], box[1]]
        _between(sub, sub[i].copy(), sub[j].copy(), int(i), int(j))
    if obj.ndim == 2:
        vol = vol[:, 0, :]
    return np.moveaxis(vol, 0, axis)


def fill_between_slices(labels, values=None, *, axis=None, overwrite=False):
    """Objects drawn on some slices, filled in on the empty slices between them.

    Parameters
    ----------
    labels : ndarray of int, 2D or 3D
    values : int or sequence of int, optional
        The objects to fill (default: every object).  Each is interpolated on its own.
    axis : int, optional
        The axis the slices are stacked along (0, 1 or 2).  By default, per object, the axis
        with the most empty slices inside the object's extent; objects without such gaps are
        left as they are.
    overwrite : bool
        Let the filled voxels replace other objects (default: only background is filled).

    Returns
    -------
    ndarray
        New labels; drawn slices are never changed.

    Examples
    --------
    >>> import numpy as np
    >>> lab = np.zeros((5, 9, 9), np.uint8)
    >>> lab[0, 2:7, 2:7] = 1; lab[4, 3:6, 3:6] = 1      # a 5×5 square and a 3×3 square
    >>> out = fill_between_slices(lab)
    >>> [int((out[z] == 1).sum()) for z in range(5)]  # half-way: the 5×5 without its corners
    [25, 25, 21, 21, 9]
    """
    lab = v.check_labels(labels)
    if values is None:
        todo = v.object_values(lab)
    else:
        seq = [values] if np.ndim(values) == 0 else list(values)
        todo = [v.check_value(lab, x, "values") for x in seq]
    if axis is not None and (isinstance(axis, bool) or not isinstance(axis, (int, np.integer))
                             or not 0 <= axis < lab.ndim):
        raise v.EditingError(f"axis must be 0 … {lab.ndim - 1} for labels of shape {lab.shape}, "
                             f"got {axis!r}")
    out = lab.copy()
    for val in todo:
        obj = lab == val
        ax = choose_axis(obj) if axis is None else int(axis)
        if ax is None:
            continue
        filled = interpolate_mask(obj, ax) & ~obj
        free = (lab != val) if overwrite else (lab == 0)
        out[filled & free & (out == 0 if not overwrite else True)] = val
    return out
