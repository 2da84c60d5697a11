"""Phase 1.6b: the epsilon spatial split (paper §3.1.6).

Clustering by intensity puts similar-looking but spatially unrelated tissue (left and right
kidney, two lesions) into one cluster.  The paper: if a cluster's pixels are spread further than
epsilon, the far pixels are identified and, "if their density is great enough", become another
cluster.  Here: the cluster's connected components (8/26-connectivity) that are dense enough
(at least ``min_fraction`` of the cluster and ``min_voxels``) are grouped so that components
whose nearest voxels are within ``epsilon_mm`` of each other (centre to centre, in mm) share a
group; each group beyond the largest becomes a new object.  Small fragments stay with the
cluster's main object.

Why voxel distance and not the bounding-box gap (the grouping before issue 21's second round,
still ``distance="boxes"``): a part lying inside a larger part's box — a lesion in the brain, a
nucleus among others, a kidney beside a C-shaped bowel loop — has box gap 0 to it and was always
joined to it, however far its voxels were.  The distance is found without a full-size distance
map: the box gap is a lower bound of the voxel distance, so only pairs whose boxes are within
epsilon are examined, each by a k-d tree (``scipy.spatial.cKDTree``) on the parts' surface
voxels (the nearest voxels of two disjoint parts are on their 6-connected surfaces) restricted
to the other part's box grown by epsilon.

Relative to the parts' size (``radius_fraction``, ``SegmentParams.split_radius_fraction``,
default 0.2 since issue 21's third round): two parts join only when also within that fraction of
the smaller one's equivalent radius.  At a fine spacing small objects a few voxels apart
(nuclei) are not parts of one thing, and ε in mm cannot tell them from a big organ's pieces; the
bound scales with the objects, so it is the same at any spacing, and parts of 25 mm radius and
more are grouped within the full epsilon as before.  Chosen on the real-scan table's tuning
cases (docs/segmentation.md, "The epsilon split's rule").
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi
from scipy.spatial import cKDTree

from .errors import Cancelled, SegmentationError


def _box_gap_mm(b1, b2, spacing) -> float:
    gap = [max(0, s2.start - s1.stop, s1.start - s2.stop) * sp
           for s1, s2, sp in zip(b1, b2, spacing)]
    return float(np.sqrt(np.sum(np.square(gap))))


#: How parts are compared: nearest voxels (the default) or bounding boxes (the earlier rule).
DISTANCES = ("voxels", "boxes")


class _Parts:
    """Union–find over a cluster's dense parts (component numbers)."""

    def __init__(self, ids):
        self.root = {int(i): int(i) for i in ids}

    def find(self, i):
        root = self.root
        while root[i] != i:
            root[i] = root[root[i]]
            i = root[i]
        return i

    def join(self, a, b):
        self.root[self.find(a)] = self.find(b)

    def groups(self):
        out = {}
        for i in self.root:
            out.setdefault(self.find(i), []).append(i)
        return list(out.values())


def _grown_box_mask(points, box, epsilon_mm, spacing):
    """Which of ``points`` (mm, index × spacing) lie in ``box`` grown by epsilon on every
    side."""
    lo = np.array([s.start for s in box], float) * spacing - epsilon_mm
    hi = np.array([s.stop - 1 for s in box], float) * spacing + epsilon_mm
    return np.all((points >= lo) & (points <= hi), axis=1)


def equivalent_radius_mm(voxels, spacing) -> np.ndarray:
    """The radius (mm) of the ball (3D) or disc (2D) with the volume of ``voxels`` voxels of
    ``spacing`` (mm per axis)."""
    v = np.asarray(voxels, float) * float(np.prod(spacing))
    if len(spacing) == 2:
        return np.sqrt(v / np.pi)
    return np.cbrt(3.0 * v / (4.0 * np.pi))


def reach_of_parts(sizes, spacing, radius_fraction):
    """``{part: radius_fraction × its equivalent radius (mm)}`` for ``sizes`` {part: voxels}:
    the per-part bound of :func:`group_parts_by_voxel_distance` under the relative rule."""
    parts = list(sizes)
    r = equivalent_radius_mm([sizes[p] for p in parts], spacing)
    return {p: float(radius_fraction * x) for p, x in zip(parts, r)}


def group_parts_by_voxel_distance(surfaces, boxes, spacing, epsilon_mm, reach=None):
    """Group parts whose nearest voxels are within ``epsilon_mm`` (single linkage).

    Parameters
    ----------
    surfaces : dict part → (n, ndim) float array — each part's surface voxel centres in mm
      (index × spacing, one common origin); any superset of the surface is also correct.
    boxes : dict part → tuple of slices — each part's bounding box (index space).
    spacing : sequence of float — mm per axis.
    epsilon_mm : float — parts this close (voxel centre to voxel centre) share a group.
    reach : dict part → float (mm) or None — when given, a pair joins only when its distance is
      also within the smaller ``reach`` of the two (:func:`reach_of_parts`: a fraction of the
      part's equivalent radius), i.e. within ``min(epsilon_mm, reach[a], reach[b])``.

    Returns
    -------
    list of lists of parts — the groups, in no particular order.

    Examples
    --------
    >>> pts = {1: np.array([[0.0, 0.0]]), 2: np.array([[0.0, 3.0]]), 3: np.array([[0.0, 9.0]])}
    >>> bx = {1: (slice(0, 1), slice(0, 1)), 2: (slice(0, 1), slice(3, 4)),
    ...       3: (slice(0, 1), slice(9, 10))}
    >>> sorted(sorted(g) for g in group_parts_by_voxel_distance(pts, bx, (1, 1), 4.0))
    [[1, 2], [3]]
    """
    spacing = np.asarray(spacing, float)
    parts = _Parts(surfaces)
    ids = sorted(surfaces)
    trees = {}
    for a, b in _candidate_pairs(ids, boxes, spacing, epsilon_mm):
        if parts.find(a) == parts.find(b):
            continue
        limit = epsilon_mm if reach is None else min(epsilon_mm, reach[a], reach[b])
        big, small = (a, b) if len(surfaces[a]) >= len(surfaces[b]) else (b, a)
        query = surfaces[small][_grown_box_mask(surfaces[small], boxes[big], limit, spacing)]
        if not len(query):
            continue
        near = surfaces[big][_grown_box_mask(surfaces[big], boxes[small], limit, spacing)]
        if not len(near):
            continue
        if len(near) == len(surfaces[big]):  # the whole part: keep its tree for other pairs
            if big not in trees:
                trees[big] = cKDTree(surfaces[big])
            tree = trees[big]
        else:
            tree = cKDTree(near)
        # a hair above the limit: cKDTree's upper bound is strict, the rule is "within"
        dist, _ = tree.query(query, k=1, distance_upper_bound=limit * (1 + 1e-9) + 1e-12)
        if np.isfinite(dist).any():
            parts.join(a, b)
    return parts.groups()


def _candidate_pairs(ids, boxes, spacing, epsilon_mm):
    """Pairs of parts whose boxes could hold voxels within epsilon: the gap between the
    nearest voxel centres two boxes could hold bounds the parts' distance from below."""
    if len(ids) < 2:
        return []
    lo = np.array([[s.start for s in boxes[i]] for i in ids], float)
    hi = np.array([[s.stop - 1 for s in boxes[i]] for i in ids], float)
    gap = np.maximum(0.0, np.maximum(lo[None, :, :] - hi[:, None, :],
                                     lo[:, None, :] - hi[None, :, :])) * spacing
    near = np.sqrt(np.square(gap).sum(-1)) <= epsilon_mm
    ia, ib = np.nonzero(np.triu(near, 1))
    return [(ids[i], ids[j]) for i, j in zip(ia.tolist(), ib.tolist())]


def _surface_points(comp, dense, structure_6, spacing, offset):
    """Each dense part's 6-connected surface voxels as mm coordinates (index × spacing, in
    the image's index space: ``offset`` is the box's corner)."""
    inside = comp > 0
    surface = inside & ~ndi.binary_erosion(inside, structure_6, border_value=0)
    flat = np.flatnonzero(surface)
    del surface, inside
    part = comp.ravel()[flat]
    keep = np.isin(part, dense)
    flat, part = flat[keep], part[keep]
    order = np.argsort(part, kind="stable")
    flat, part = flat[order], part[order]
    coords = np.stack(np.unravel_index(flat, comp.shape), 1).astype(float)
    coords = (coords + np.asarray(offset, float)) * np.asarray(spacing, float)
    cuts = np.searchsorted(part, dense)
    ends = np.searchsorted(part, dense, side="right")
    return {int(d): coords[s:e] for d, s, e in zip(dense, cuts, ends)}


def _group_by_boxes(dense, cboxes, spacing, epsilon_mm):
    parts = _Parts(dense)
    for ia, a in enumerate(dense):
        for b in dense[ia + 1:]:
            if _box_gap_mm(cboxes[a - 1], cboxes[b - 1], spacing) <= epsilon_mm:
                parts.join(int(a), int(b))
    return parts.groups()


def epsilon_split(labels, *, epsilon_mm: float, spacing=None, min_fraction: float = 0.05,
                  min_voxels: int = 20, skip=(0,), cancel=None, distance: str = "voxels",
                  radius_fraction: float | None = None):
    """Split spatially distant dense parts of each cluster into new objects.

    Parameters
    ----------
    labels : integer ndarray, 2D or 3D — cluster IDs.
    epsilon_mm : float — parts further apart than this are separated.
    spacing : sequence of float or None — mm per axis (default 1).
    min_fraction, min_voxels : a part must hold at least this share of its cluster and this many
      voxels to become an object of its own ("density great enough").
    skip : IDs never split (the anonymous background 0 by default).
    cancel : callable or None — checked after each cluster.
    distance : {"voxels", "boxes"} — "voxels": the distance between two parts' nearest voxel
      centres (mm); "boxes": the gap between their bounding boxes (the earlier rule: a part
      inside another's box is always joined to it).
    radius_fraction : float or None — with ``distance="voxels"``, two parts join only when
      they are also within this fraction of the smaller one's equivalent radius (mm; the ball
      of its volume): a bound relative to the objects' own size, so nuclei a few voxels apart
      stay apart at any spacing while a big organ's pieces still join within epsilon.  None =
      epsilon alone.

    Returns
    -------
    new_labels : ndarray (uint8, or uint16 when the IDs exceed 255)
    parent : ndarray of int64 — ``parent[new_id]`` is the cluster the object came from.
    created : int — how many objects the split added.

    Examples
    --------
    >>> lab = np.zeros((10, 30), np.uint8); lab[2:6, 2:6] = 1; lab[2:6, 22:26] = 1
    >>> new, parent, created = epsilon_split(lab, epsilon_mm=5, min_voxels=4)
    >>> created, sorted(np.unique(new).tolist()), parent.tolist()
    (1, [0, 1, 2], [0, 1, 1])
    """
    lab = np.asarray(labels)
    if lab.ndim not in (2, 3) or lab.dtype.kind not in "iu" or lab.size == 0:
        raise SegmentationError(f"epsilon_split: expected a non-empty 2D or 3D integer label "
                                f"array, got shape {lab.shape} dtype {lab.dtype}")
    spacing = (1.0,) * lab.ndim if spacing is None else tuple(float(s) for s in spacing)
    if len(spacing) != lab.ndim:
        raise SegmentationError(f"epsilon_split: spacing {spacing} has {len(spacing)} entries for "
                                f"labels of shape {lab.shape}")
    if not epsilon_mm > 0:
        raise SegmentationError(f"epsilon_split: epsilon_mm must be > 0, got {epsilon_mm}")
    if radius_fraction is not None and not radius_fraction > 0:
        raise SegmentationError(f"epsilon_split: radius_fraction must be > 0 or None, got "
                                f"{radius_fraction}")
    if distance not in DISTANCES:
        raise SegmentationError(f"epsilon_split: distance must be one of {DISTANCES}, got "
                                f"{distance!r}")
    n_clusters = int(lab.max()) + 1
    parent = list(range(n_clusters))
    structure = ndi.generate_binary_structure(lab.ndim, lab.ndim)
    structure_6 = ndi.generate_binary_structure(lab.ndim, 1)
    boxes = ndi.find_objects(lab.astype(np.int64, copy=False) if lab.dtype == np.uint64 else lab)
    out = lab.astype(np.uint16, copy=True)  # downcast at the end if the IDs fit uint8
    created = 0
    for c in range(1, n_clusters):  # label 0 is never split (find_objects skips it too)
        if c in skip or c - 1 >= len(boxes) or boxes[c - 1] is None:
            continue
        box = boxes[c - 1]
        sub = lab[box] == c
        comp, n = ndi.label(sub, structure)
        if n < 2:
            continue
        sizes = np.bincount(comp.ravel())[1:]
        total = sizes.sum()
        dense = np.flatnonzero((sizes >= min_voxels) & (sizes >= min_fraction * total)) + 1
        if len(dense) < 2:
            continue
        cboxes = ndi.find_objects(comp)
        if distance == "boxes":
            groups = _group_by_boxes(dense, cboxes, spacing, epsilon_mm)
        else:
            offset = [sl.start for sl in box]
            surfaces = _surface_points(comp, dense, structure_6, spacing, offset)
            boxes_of = {int(d): tuple(slice(sl.start + o, sl.stop + o)
                                      for sl, o in zip(cboxes[d - 1], offset)) for d in dense}
            reach = None if radius_fraction is None else reach_of_parts(
                {int(d): int(sizes[d - 1]) for d in dense}, spacing, radius_fraction)
            groups = group_parts_by_voxel_distance(surfaces, boxes_of, spacing, epsilon_mm,
                                                   reach)
        if len(groups) < 2:
            continue
        # largest first; equal sizes by their first component (label order), as before
        ordered = sorted(groups, key=lambda g: (-sizes[np.array(g) - 1].sum(), min(g)))
        if n_clusters + created + len(ordered) - 1 > 65536:
            raise SegmentationError("epsilon_split: more than 65535 objects; raise "
                                    "epsilon_mm or split_min_voxels")
        new_id = np.zeros(n + 1, np.uint16)  # component number → its new ID (0 = stays c)
        for g in ordered[1:]:
            new_id[g] = n_clusters + created
            parent.append(c)
            created += 1
        moved = new_id[comp]
        region = out[box]
        np.copyto(region, moved, where=moved > 0)  # one pass over the box for all groups
        del comp, moved
        if cancel is not None and cancel():
            raise Cancelled("segmentation cancelled during the epsilon split")
    if n_clusters + created <= 256:
        out = out.astype(np.uint8)
    return out, np.array(parent, np.int64), created
