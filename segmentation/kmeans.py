"""Phase 1.3: a few rounds of k-means from the SOM's centres (paper §3.1.3, eq. 2)."""

from __future__ import annotations

import numpy as np

from . import _kernels
from .errors import Cancelled, SegmentationError


_SERIAL_ROWS = 1 << 18  # up to this many rows one thread (same result; see kmeans_assign_serial)


def _check(X, centres, valid):
    X = np.asarray(X)
    c = np.asarray(centres)
    if X.ndim != 2 or c.ndim != 2 or X.shape[1] != c.shape[1] or c.shape[0] < 1:
        raise SegmentationError(f"kmeans_rounds: features {X.shape} and centres {c.shape} must be "
                                "(n, d) and (k, d) with the same d")
    if c.shape[0] > 254:
        raise SegmentationError(f"kmeans_rounds: at most 254 clusters, got {c.shape[0]}")
    if valid is not None and np.asarray(valid).shape != (X.shape[0],):
        raise SegmentationError(f"kmeans_rounds: valid has shape {np.asarray(valid).shape}, "
                                f"expected ({X.shape[0]},)")
    return (np.ascontiguousarray(X, np.float32), np.ascontiguousarray(c, np.float64))


def kmeans_rounds(X, centres, *, rounds: int = 3, valid=None, fixed=None, cancel=None,
                  progress=None):
    """Lloyd k-means for a fixed number of rounds (not to convergence).

    Each round assigns every valid row to its nearest centre, then moves each centre to the mean
    of its rows (an empty cluster keeps its centre).  ``rounds=0`` only assigns.

    Parameters
    ----------
    X : ndarray (n, d) float32
    centres : ndarray (k, d)
    rounds : int
    valid : bool ndarray (n,) or None — rows outside get label 255 and do not count.
    fixed : bool ndarray (k,) or None — centres that keep their position (rows are still
      assigned to them); the pipeline anchors a rare bright mode's centre this way, because its
      mean would otherwise be dragged into the tail of the big neighbouring class.
    cancel : callable or None — checked after each round; True raises :class:`Cancelled`.
    progress : callable(fraction) or None

    Returns
    -------
    labels : ndarray (n,) uint8
    centres : ndarray (k, d) float64 — the centres the final assignment used
    counts : ndarray (k,) int64
    inertia : list of float — sum of squared distances after each assignment

    Examples
    --------
    >>> X = np.array([[0.0], [0.1], [0.9], [1.0]], np.float32)
    >>> lab, cen, cnt, _ = kmeans_rounds(X, np.array([[0.2], [0.6]]), rounds=2)
    >>> lab.tolist(), cnt.tolist()
    ([0, 0, 1, 1], [2, 2])
    """
    X, cen = _check(X, centres, valid)
    n = X.shape[0]
    v = np.ones(n, np.bool_) if valid is None else np.ascontiguousarray(valid, np.bool_)
    labels = np.full(n, 255, np.uint8)
    inertia = []
    assign = _kernels.kmeans_assign if n > _SERIAL_ROWS else _kernels.kmeans_assign_serial
    for r in range(rounds + 1):
        sums, counts, inert = assign(X, v, cen, labels)
        inertia.append(float(inert))
        if r == rounds:
            break
        nz = counts > 0
        if fixed is not None:
            nz &= ~np.asarray(fixed, np.bool_)
        cen = cen.copy()
        cen[nz] = sums[nz] / counts[nz, None]
        if cancel is not None and cancel():
            raise Cancelled("segmentation cancelled during k-means")
        if progress is not None:
            progress((r + 1) / (rounds + 1))
    return labels, cen, counts, inertia
