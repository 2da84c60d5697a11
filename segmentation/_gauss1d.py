"""One axis of ``scipy.ndimage.gaussian_filter1d`` (``mode="reflect"``, order 0 or 1) on a 3D
float32 volume, bit for bit as scipy computes it, for the grow's features.

scipy's ``correlate1d`` copies each line into a float64 buffer extended by reflection, then for
a symmetric kernel ``w`` (centre ``w0``, radius ``r``) sets ``out = x[i]·w0`` and adds
``(x[i-d] + x[i+d])·w[d]`` for ``d`` from ``r`` down to 1 (an antisymmetric one — the first
derivative — subtracts instead: ``(x[i-d] - x[i+d])·w[d]``), and rounds the sum to float32.
:func:`gauss_axis` does the same operations in the same order per voxel, with the weights read
off scipy's own response to a unit impulse (so they are its numbers), but walks the volume
plane by plane and row by row with the contiguous last axis innermost instead of gathering
every line into a buffer: on the grow's small volumes scipy's per-line machinery was most of
the time (``tests/segmentation/test_grow_fused.py`` compares the two on odd shapes, short
axes and anisotropic σ).
"""

from __future__ import annotations

import functools

import numpy as np
from numba import njit
from scipy import ndimage as ndi


@functools.lru_cache(maxsize=32)
def half_weights(sigma, order, truncate):
    """``(w[0], w[1], …, w[r])`` of scipy's order-``order`` Gaussian for ``σ``, as its
    correlation uses them: ``w[d]`` multiplies the pair at distance ``d`` (read-only)."""
    radius = int(truncate * float(sigma) + 0.5)
    impulse = np.zeros(2 * radius + 1)
    impulse[radius] = 1.0
    out = ndi.gaussian_filter1d(impulse, sigma, 0, order, mode="constant",
                                truncate=truncate)[radius:].copy()
    out.setflags(write=False)
    return out


@njit(cache=True, inline="always")
def _reflect(i, n):
    """scipy's ``reflect`` extension (d c b a | a b c d | d c b a), any distance."""
    period = 2 * n
    m = i % period
    if m < 0:
        m += period
    return m if m < n else period - 1 - m


@njit(cache=True)
def _pass_outer(src, out, half, antisym, axis):
    """Axis 0 or 1 of a C-contiguous 3D array: rows of the last axis at a time."""
    A, B, C = src.shape
    n = A if axis == 0 else B
    r = half.shape[0] - 1
    acc = np.empty(C)
    at = np.empty(n + 2 * r, np.int64)   # at[i + r]: the row read for position i
    for k in range(n + 2 * r):
        at[k] = _reflect(k - r, n)
    for a in range(A):
        for b in range(B):
            i = a if axis == 0 else b
            for c in range(C):
                acc[c] = np.float64(src[a, b, c]) * half[0]
            for d in range(r, 0, -1):
                lo = at[i - d + r]
                hi = at[i + d + r]
                w = half[d]
                if axis == 0:
                    left, right = src[lo, b], src[hi, b]
                else:
                    left, right = src[a, lo], src[a, hi]
                if antisym:
                    for c in range(C):
                        acc[c] += (np.float64(left[c]) - np.float64(right[c])) * w
                else:
                    for c in range(C):
                        acc[c] += (np.float64(left[c]) + np.float64(right[c])) * w
            for c in range(C):
                out[a, b, c] = np.float32(acc[c])


@njit(cache=True, inline="always")
def _row_radius2(line, out_row, half, antisym, C):
    """One padded row through a radius-2 kernel: per voxel the centre, then the pair at 2,
    then the pair at 1 — the order of the general loop below — in a single loop over the row
    (2.7× faster on 31-voxel rows than a pass over the row per distance)."""
    w0, w1, w2 = half[0], half[1], half[2]
    if antisym:
        for c in range(C):
            acc = line[c + 2] * w0
            acc += (line[c] - line[c + 4]) * w2
            acc += (line[c + 1] - line[c + 3]) * w1
            out_row[c] = np.float32(acc)
    else:
        for c in range(C):
            acc = line[c + 2] * w0
            acc += (line[c] + line[c + 4]) * w2
            acc += (line[c + 1] + line[c + 3]) * w1
            out_row[c] = np.float32(acc)


@njit(cache=True, inline="always")
def _row_radius4(line, out_row, half, C):
    """As :func:`_row_radius2` for a symmetric radius-4 kernel: the pairs at 4, 3, 2, 1."""
    w0, w1, w2, w3, w4 = half[0], half[1], half[2], half[3], half[4]
    for c in range(C):
        acc = line[c + 4] * w0
        acc += (line[c] + line[c + 8]) * w4
        acc += (line[c + 1] + line[c + 7]) * w3
        acc += (line[c + 2] + line[c + 6]) * w2
        acc += (line[c + 3] + line[c + 5]) * w1
        out_row[c] = np.float32(acc)


@njit(cache=True)
def _pass_last(src, out, half, antisym):
    """The last (contiguous) axis: each row through a float64 buffer with reflected ends."""
    A, B, C = src.shape
    r = half.shape[0] - 1
    line = np.empty(C + 2 * r)
    acc = np.empty(C)
    ends = np.empty(2 * r, np.int64)
    for k in range(r):
        ends[k] = _reflect(k - r, C)
        ends[r + k] = _reflect(C + k, C)
    for a in range(A):
        for b in range(B):
            for k in range(C):
                line[r + k] = src[a, b, k]
            for k in range(r):   # the reflected ends
                line[k] = src[a, b, ends[k]]
                line[C + r + k] = src[a, b, ends[r + k]]
            if r == 2:   # σ 0.6 (the grow's scale): both pairs per voxel, one loop SIMD-wide
                _row_radius2(line, out[a, b], half, antisym, C)
                continue
            if r == 4 and not antisym:   # σ 1 (the local std's scale)
                _row_radius4(line, out[a, b], half, C)
                continue
            for c in range(C):
                acc[c] = line[c + r] * half[0]
            for d in range(r, 0, -1):   # the pairs farthest first, each over the whole row
                w = half[d]
                if antisym:
                    for c in range(C):
                        acc[c] += (line[c + r - d] - line[c + r + d]) * w
                else:
                    for c in range(C):
                        acc[c] += (line[c + r - d] + line[c + r + d]) * w
            for c in range(C):
                out[a, b, c] = np.float32(acc[c])


def gauss_axis(volume, sigma, axis, order=0, truncate=4.0):
    """``scipy.ndimage.gaussian_filter1d(volume, sigma, axis, order, output=np.float32,
    truncate=truncate)`` (``mode="reflect"``) of a 3D float32 array, bit for bit; ``order``
    0 or 1, ``σ`` > 0."""
    src = np.ascontiguousarray(volume, np.float32)
    half = half_weights(float(sigma), int(order), float(truncate))
    out = np.empty(src.shape, np.float32)
    if axis == 2:
        _pass_last(src, out, half, order == 1)
    else:
        _pass_outer(src, out, half, order == 1, axis)
    return out
