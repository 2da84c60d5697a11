"""Phase 1.6a: majority-vote recombination (paper §3.1.6, Fig. 11)."""

from __future__ import annotations

import numpy as np

from . import _kernels
from .errors import Cancelled, SegmentationError


def majority_vote(labels, *, edges=None, iterations: int = 1, min_votes: int = 0,
                  invalid: int | None = None, features=None, centres=None, gate: float = 0.0,
                  cancel=None, return_changes: bool = False):
    """Replace each label by its neighbours' plurality label, leaving edge voxels alone.

    Neighbours: the 8-neighbourhood in 2D, 26 in 3D (the centre does not vote; neighbours
    outside the array or equal to ``invalid`` do not vote).  A voxel keeps its label when that
    label ties with the plurality or when the plurality has fewer than ``min_votes`` votes.
    Passes are Jacobi style (each reads the previous pass), so the result does not depend on
    the scan order.

    Parameters
    ----------
    labels : integer ndarray, 2D or 3D (uint8 or uint16)
    edges : bool ndarray of the same shape or None — protected voxels (they still vote).
    iterations : int
    min_votes : int
    invalid : int or None — a label that is outside the region (never changed, never votes).
    features, centres, gate : optional evidence gate.  ``features`` has the labels' shape plus
      a trailing feature axis, ``centres[label]`` is each label's centre.  With ``gate > 0`` a
      voxel only changes to the plurality label if its distance to that label's centre is at
      most ``gate`` × its distance to its own label's centre — so a thin bright structure is
      not voted away and a dark region does not grow into a bright one just because its own
      neighbours' votes are split by noise.  0 = the paper's plain vote.
    cancel : callable or None — checked after each pass.
    return_changes : bool — also return the list of changed-voxel counts per pass.

    Examples
    --------
    The 3×3 case of Fig. 11: the centre is surrounded mostly by cluster 4 and becomes 4.

    >>> lab = np.array([[4, 4, 2], [4, 1, 4], [3, 4, 4]], np.uint8)
    >>> int(majority_vote(lab)[1, 1])
    4
    """
    lab = np.asarray(labels)
    if lab.ndim not in (2, 3) or lab.dtype.kind not in "iu" or lab.size == 0:
        raise SegmentationError(f"majority_vote: expected a non-empty 2D or 3D integer label "
                                f"array, got shape {lab.shape} dtype {lab.dtype}")
    if edges is not None and np.asarray(edges).shape != lab.shape:
        raise SegmentationError(f"majority_vote: edges shape {np.asarray(edges).shape} differs "
                                f"from labels shape {lab.shape}")
    dtype = np.uint8 if lab.max(initial=0) < 255 and (invalid is None or invalid <= 255) else np.uint16
    inv = np.iinfo(dtype).max if invalid is None else int(invalid)
    shape3 = (1,) * (3 - lab.ndim) + lab.shape
    cur = np.array(lab, dtype, order="C", copy=True).reshape(shape3)  # never write the input
    nlab = int(cur[cur != inv].max(initial=0)) + 1 if invalid is not None else int(cur.max()) + 1
    prot = (np.zeros((0, 0, 0), np.bool_) if edges is None
            else np.ascontiguousarray(edges, np.bool_).reshape(shape3))
    if gate > 0:
        if features is None or centres is None:
            raise SegmentationError("majority_vote: gate > 0 needs features and centres")
        feats = np.asarray(features, np.float32)
        if feats.shape[:-1] != lab.shape:
            raise SegmentationError(f"majority_vote: features shape {feats.shape} does not match "
                                    f"labels shape {lab.shape} plus a feature axis")
        feats = np.ascontiguousarray(feats).reshape(shape3 + feats.shape[-1:])
        cen = np.ascontiguousarray(centres, np.float64)
        if cen.ndim != 2 or cen.shape[1] != feats.shape[-1] or cen.shape[0] < nlab:
            raise SegmentationError(f"majority_vote: centres shape {cen.shape} must be (labels, "
                                    f"{feats.shape[-1]}) covering labels 0..{nlab - 1}")
    else:
        feats = np.zeros((1, 1, 1, 1), np.float32)
        cen = np.zeros((1, 1))
    changes = []
    out = np.empty_like(cur)
    for _ in range(iterations):
        n = _kernels.majority_vote(cur, prot, out, nlab, inv, int(min_votes), feats, cen,
                                   float(gate) ** 2)
        changes.append(int(n))
        cur, out = out, cur
        if cancel is not None and cancel():
            raise Cancelled("segmentation cancelled during majority vote")
        if n == 0:
            break
    result = cur.reshape(lab.shape)
    return (result, changes) if return_changes else result
