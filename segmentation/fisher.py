"""Phase 1.4: Fisher discriminant refinement (paper §3.1.4, eq. 4) with the closed-form ΔJ.

    J = Σ_{i<j} ‖m_i − m_j‖² / Σ_i g(v_i),   g(v) = Σ_f v_f²  ("sum_sq", eq. 4's vᵀv)
                                              or   Σ_f v_f   ("sum", the trace reading)

with m_i and v_i the per-feature mean and (population) variance of cluster i.  The numerator is
``k Σ‖m_i‖² − ‖Σ m_i‖²``, so moving one voxel from a to b changes only the counts, sums and sums
of squares of a and b: the new J costs O(d) per candidate, no pass over the data.  The sweep is
sequential (a move changes the statistics the next voxel sees), as the paper describes.

As written, eq. 4 rewards draining a cluster (a tiny, far cluster has ~0 variance and a large
mean separation), so a minimum-size guard is mandatory: no cluster may shrink below
``min_fraction`` of its size before refinement.
"""

from __future__ import annotations

import numpy as np

from . import _kernels
from .errors import Cancelled, SegmentationError

READINGS = {"sum_sq": 0, "sum": 1}
_CHUNK = 1 << 20


def _check(X, labels, k):
    X = np.asarray(X)
    lab = np.asarray(labels)
    if X.ndim != 2 or lab.shape != (X.shape[0],):
        raise SegmentationError(f"fisher: features {X.shape} and labels {lab.shape} must be (n, d) "
                                "and (n,)")
    if k < 1 or k > 254:
        raise SegmentationError(f"fisher: k must be in 1..254, got {k}")
    return np.ascontiguousarray(X, np.float32), lab


def _reading(reading: str) -> int:
    if reading not in READINGS:
        raise SegmentationError(f"fisher: reading must be one of {', '.join(READINGS)}, "
                                f"got {reading!r}")
    return READINGS[reading]


def fisher_ratio(X, labels, *, k: int, reading: str = "sum_sq") -> float:
    """J of eq. 4 for a labelling (label 255 = not counted; empty clusters left out).

    >>> X = np.array([[0.0], [0.2], [1.0], [1.2]], np.float32)
    >>> round(fisher_ratio(X, np.array([0, 0, 1, 1], np.uint8), k=2, reading="sum"), 3)
    50.0
    """
    X, lab = _check(X, labels, k)
    cnt, S, Q = _kernels.fisher_stats(X, np.ascontiguousarray(lab, np.uint8), k, 255)
    return float(_kernels.fisher_j(cnt, S, Q, _reading(reading)))


def fisher_delta(X, labels, index: int, target: int, *, k: int, reading: str = "sum_sq") -> float:
    """Closed-form change of J if row ``index`` moved to cluster ``target`` (nothing is moved).

    >>> X = np.array([[0.0], [0.25], [1.0], [1.25], [0.875]], np.float32)
    >>> lab = np.array([0, 0, 1, 1, 0], np.uint8)     # 0.875 sits in the wrong cluster
    >>> moved = np.array([0, 0, 1, 1, 1], np.uint8)
    >>> d = fisher_delta(X, lab, 4, 1, k=2)
    >>> d > 0, bool(abs(d - (fisher_ratio(X, moved, k=2) - fisher_ratio(X, lab, k=2))) < 1e-9 * d)
    (True, True)
    """
    X, lab = _check(X, labels, k)
    lab = np.ascontiguousarray(lab, np.uint8)
    cnt, S, Q = _kernels.fisher_stats(X, lab, k, 255)
    return float(_kernels.delta_j(cnt, S, Q, X[index].astype(np.float64), int(lab[index]),
                                  int(target), _reading(reading)))


def fisher_refine(X, labels, *, k: int, reading: str = "sum_sq", sweeps: int = 3,
                  tol: float = 1e-4, min_fraction: float = 0.5, candidates=None,
                  nearest_only: bool = False, cancel=None, progress=None):
    """Move voxels between clusters while that raises J (eq. 4); returns (labels, info).

    Parameters
    ----------
    X : ndarray (n, d) float32 — the k-means features.
    labels : ndarray (n,) uint8 — k-means labels, 255 = outside the mask (never moved).
    k : int
    reading : {"sum_sq", "sum"} — the variance term as Σ v_f² or Σ v_f.
    sweeps : int — at most this many passes over the data.
    tol : float — stop when a sweep raises J by less than this fraction.
    min_fraction : float — the guard: cluster i never drops below ``min_fraction · n_i``
      members (n_i before refinement), and never below 1.
    candidates : bool ndarray (n,) or None — only these rows may move (e.g. ambiguous voxels).
    nearest_only : bool — a row may only move to the nearest other cluster (by current means);
      without it eq. 4 moves bright outliers into the largest cluster, however far it is.
    cancel, progress : callables, checked/reported every 2²⁰ rows.

    Returns
    -------
    labels : ndarray (n,) uint8 (a new array)
    info : dict with ``j_before``, ``j_after``, ``moves`` (total), ``sweeps`` (done), and the
      refined clusters' ``counts`` (k,) and ``centres`` (k, d).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> X = np.concatenate([rng.normal(0, .1, 50), rng.normal(1, .1, 50)]).astype(np.float32)[:, None]
    >>> lab = (X[:, 0] > 0.2).astype(np.uint8)   # a slightly wrong split
    >>> new, info = fisher_refine(X, lab, k=2, reading="sum")
    >>> info["j_after"] >= info["j_before"]
    True
    """
    X, lab = _check(X, labels, k)
    r = _reading(reading)
    out = np.array(lab, np.uint8, copy=True)
    n = X.shape[0]
    cand = np.zeros(0, np.bool_) if candidates is None else np.ascontiguousarray(candidates, np.bool_)
    if cand.size and cand.shape != (n,):
        raise SegmentationError(f"fisher: candidates has shape {cand.shape}, expected ({n},)")
    cnt, S, Q = _kernels.fisher_stats(X, out, k, 255)
    j0 = float(_kernels.fisher_j(cnt, S, Q, r))
    min_size = np.maximum(1.0, float(min_fraction) * cnt)  # the guard, per cluster
    j = j0
    total = 0
    done = 0
    for s in range(sweeps):
        j_start = j
        for lo in range(0, n, _CHUNK):
            hi = min(n, lo + _CHUNK)
            moves, j = _kernels.fisher_sweep(X, out, cnt, S, Q, r, min_size, cand, 0.0, 255, lo,
                                             hi, bool(nearest_only))
            total += int(moves)
            if cancel is not None and cancel():
                raise Cancelled("segmentation cancelled during Fisher refinement")
            if progress is not None:
                progress((s + hi / n) / sweeps)
        done += 1
        if j - j_start <= tol * abs(j_start):
            break
    nz = cnt > 0
    centres = np.zeros(S.shape)
    centres[nz] = S[nz] / cnt[nz, None]
    return out, {"j_before": j0, "j_after": float(j), "moves": total, "sweeps": done,
                 "counts": cnt.astype(np.int64), "centres": centres}
