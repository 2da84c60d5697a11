"""Phase 1.6b: the epsilon spatial split (paper §3.1.6).

Clustering by intensity puts similar-looking but spatially unrelated tissue (left and right
kidney, two lesions) into one cluster.  The paper: if a cluster's pixels are spread further than
epsilon, the far pixels are identified and, "if their density is great enough", become another
cluster.  Here: the cluster's connected components (8/26-connectivity) that are dense enough
(at least ``min_fraction`` of the cluster and ``min_voxels``) are grouped so that components
whose bounding boxes are within ``epsilon_mm`` of each other share a group; each group beyond the
largest becomes a new object.  Small fragments stay with the cluster's main object.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi

from .errors import Cancelled, SegmentationError


def _box_gap_mm(b1, b2, spacing) -> float:
    gap = [max(0, s2.start - s1.stop, s1.start - s2.stop) * sp
           for s1, s2, sp in zip(b1, b2, spacing)]
    return float(np.sqrt(np.sum(np.square(gap))))


def epsilon_split(labels, *, epsilon_mm: float, spacing=None, min_fraction: float = 0.05,
                  min_voxels: int = 20, skip=(0,), cancel=None):
    """Split spatially distant dense parts of each cluster into new objects.

    Parameters
    ----------
    labels : integer ndarray, 2D or 3D — cluster IDs.
    epsilon_mm : float — parts whose bounding boxes are further apart than this are separated.
    spacing : sequence of float or None — mm per axis (default 1).
    min_fraction, min_voxels : a part must hold at least this share of its cluster and this many
      voxels to become an object of its own ("density great enough").
    skip : IDs never split (the anonymous background 0 by default).
    cancel : callable or None — checked after each cluster.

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
    n_clusters = int(lab.max()) + 1
    parent = list(range(n_clusters))
    structure = ndi.generate_binary_structure(lab.ndim, lab.ndim)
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
        # union-find over dense components: join when the bounding-box gap is within epsilon
        root = {i: i for i in dense}

        def find(i):
            while root[i] != i:
                root[i] = root[root[i]]
                i = root[i]
            return i

        for ia, a in enumerate(dense):
            for b in dense[ia + 1:]:
                if _box_gap_mm(cboxes[a - 1], cboxes[b - 1], spacing) <= epsilon_mm:
                    root[find(a)] = find(b)
        groups = {}
        for i in dense:
            groups.setdefault(find(i), []).append(i)
        if len(groups) < 2:
            continue
        ordered = sorted(groups.values(), key=lambda g: -sizes[np.array(g) - 1].sum())
        for g in ordered[1:]:
            if n_clusters + created > 65535:
                raise SegmentationError("epsilon_split: more than 65535 objects; raise "
                                        "epsilon_mm or split_min_voxels")
            out[box][np.isin(comp, g)] = n_clusters + created
            parent.append(c)
            created += 1
        del comp
        if cancel is not None and cancel():
            raise Cancelled("segmentation cancelled during the epsilon split")
    if n_clusters + created <= 256:
        out = out.astype(np.uint8)
    return out, np.array(parent, np.int64), created
