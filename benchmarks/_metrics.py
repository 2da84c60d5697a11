"""Metrics and measurements the benchmark scripts share.

* label agreement: :func:`contingency`, :func:`adjusted_rand_index` (Hubert–Arabie, no
  sklearn), :func:`matched_dice` (Dice per true class after a Hungarian matching);
* cost: :func:`timed` (wall and CPU seconds of one call), :func:`peak_rss` (this process's
  peak resident set, from ``VmHWM``).

>>> a = np.array([0, 0, 1, 1, 2, 2])
>>> adjusted_rand_index(a, np.array([5, 5, 3, 3, 4, 4])), matched_dice(a, (a + 1) % 3, 3).tolist()
(1.0, [1.0, 1.0, 1.0])
"""

from __future__ import annotations

import resource
import time
from pathlib import Path

import numpy as np


# ---------------------------------------------------------------------------- label agreement
def contingency(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Counts table ``C[i, j] = #(a == i and b == j)`` for non-negative integer arrays."""
    a = np.asarray(a, np.int64).ravel()
    b = np.asarray(b, np.int64).ravel()
    nb = int(b.max(initial=0)) + 1
    return np.bincount(a * nb + b, minlength=(int(a.max(initial=0)) + 1) * nb).reshape(-1, nb)


def adjusted_rand_index(a, b) -> float:
    """Hubert–Arabie ARI from the contingency table (no sklearn)."""
    c = contingency(a, b).astype(np.float64)
    n = c.sum()
    if n < 2:
        return 1.0
    comb = lambda x: x * (x - 1) / 2.0  # noqa: E731
    sum_ij = comb(c).sum()
    sa = comb(c.sum(1)).sum()
    sb = comb(c.sum(0)).sum()
    expected = sa * sb / comb(n)
    max_index = 0.5 * (sa + sb)
    if max_index == expected:
        return 1.0
    return float((sum_ij - expected) / (max_index - expected))


def matched_dice(truth, pred, n_classes: int) -> np.ndarray:
    """Dice per true class after a Hungarian matching of predicted labels to classes."""
    from scipy.optimize import linear_sum_assignment

    c = contingency(truth, pred).astype(np.float64)
    if c.shape[0] < n_classes:
        c = np.vstack([c, np.zeros((n_classes - c.shape[0], c.shape[1]))])
    t = c.sum(1, keepdims=True)
    p = c.sum(0, keepdims=True)
    dice = np.where(t + p > 0, 2 * c / np.maximum(t + p, 1), 0.0)
    rows, cols = linear_sum_assignment(-dice)
    out = np.zeros(n_classes)
    for r, col in zip(rows, cols):
        if r < n_classes:
            out[r] = dice[r, col]
    return out


# ---------------------------------------------------------------------------- cost
def timed(fn):
    """``(fn(), wall seconds, CPU seconds of this process)``."""
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w0, time.process_time() - c0


def peak_rss() -> int:
    """Peak RSS of this process in bytes: VmHWM (ru_maxrss would carry the parent's peak
    across fork/exec on Linux)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
