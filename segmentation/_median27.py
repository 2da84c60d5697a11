"""The 3×3×3 median (edge-clamped, = ``scipy.ndimage.median_filter(size=3, mode="nearest")``)
as a pruned selection network, ours.

Per output voxel the 27 values are first arranged as three 3×3 grids (one per offset along the
last axis), each sorted along both of its axes; both sorts are shared between neighbouring
outputs (the triples along the first axis once per voxel of a plane, the triples along the
second axis once per voxel of a row), so each output then needs only the 73 min / 73 max of
``COMPARATORS`` below.  The inner loop is branch-free compare-and-select on a contiguous row, so
LLVM vectorises it.

``COMPARATORS`` is a median selector on 32 wires (wires 0–1 = −inf, 2–28 = the 27 inputs as grid
c−1, c, c+1, each row-major (first-axis rank, second-axis rank), 29–31 = +inf; the median is
wire 15): Batcher's odd–even merge sort of 32, pruned greedily to the comparators that change
wire 15 on some input of sorted grids.  By the 0-1 principle it is exact for every input with
sorted grids (the set is closed under monotone maps), which ``tests/segmentation/
test_median27.py`` checks on all 8000 such 0-1 inputs; the code of ``_row_medians`` is that
network after constant propagation of the ±inf wires and removal of dead outputs (the test
regenerates it).  Measured at 256³ against the sorted-plane merge it replaces: see
docs/segmentation.md "Speed and memory".
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

COMPARATORS = [
    (4, 5), (3, 4), (5, 6), (10, 11), (8, 10), (9, 10), (12, 14), (13, 15), (13, 14), (10, 14),
    (10, 12), (9, 13), (11, 15), (11, 13), (9, 10), (11, 12), (13, 14), (4, 12), (4, 8),
    (2, 10), (6, 14), (6, 10), (6, 8), (10, 12), (5, 13), (5, 9), (3, 11), (7, 11), (3, 5),
    (7, 9), (11, 13), (5, 6), (7, 8), (9, 10), (11, 12), (13, 14), (16, 17), (17, 18), (22, 23),
    (21, 22), (16, 20), (18, 22), (18, 20), (17, 21), (19, 23), (19, 21), (17, 18), (19, 20),
    (21, 22), (24, 26), (25, 27), (25, 26), (20, 28), (20, 24), (22, 26), (18, 20), (22, 24),
    (26, 28), (21, 25), (23, 27), (19, 21), (23, 25), (19, 20), (21, 22), (23, 24), (25, 26),
    (8, 24), (8, 16), (12, 20), (12, 16), (10, 18), (6, 22), (14, 22), (14, 18), (14, 16),
    (9, 25), (9, 17), (5, 21), (13, 21), (13, 17), (11, 19), (7, 23), (15, 23), (15, 19),
    (15, 17), (15, 16),
]

_ROWS = 32  # rows of the second axis per parallel task (a 2D image still spreads over threads)


@njit(cache=True, nogil=True, inline="always")
def _sort3(x, y, z):
    lo = x if x < y else y
    hi = y if x < y else x
    lo2 = lo if lo < z else z
    top = z if lo < z else lo
    mid = hi if hi < top else top
    hi2 = top if hi < top else hi
    return lo2, mid, hi2


@njit(cache=True, nogil=True)
def _column_triples(img, a, b0, b1, T):
    """T[:, b - b0 + 1, c] = the sorted (img[a−1, b, c], img[a, b, c], img[a+1, b, c]) for
    b in b0−1 .. b1 (clamped to the volume)."""
    A, B, C = img.shape
    a0 = max(a - 1, 0)
    a2 = min(a + 1, A - 1)
    for r in range(b1 - b0 + 2):
        b = min(max(b0 - 1 + r, 0), B - 1)
        for c in range(C):
            lo, mid, hi = _sort3(img[a0, b, c], img[a, b, c], img[a2, b, c])
            T[0, r, c] = lo
            T[1, r, c] = mid
            T[2, r, c] = hi


@njit(cache=True, nogil=True)
def _row_grids(T, r, G):
    """G[i·3 + j, c + 1] = the j-th smallest of T[i, r−1 .. r+1, c]; columns 0 and C+1 repeat
    the edge (the clamp along the last axis)."""
    C = T.shape[2]
    for i in range(3):
        for c in range(C):
            lo, mid, hi = _sort3(T[i, r - 1, c], T[i, r, c], T[i, r + 1, c])
            G[3 * i, c + 1] = lo
            G[3 * i + 1, c + 1] = mid
            G[3 * i + 2, c + 1] = hi
    for q in range(9):
        G[q, 0] = G[q, 1]
        G[q, C + 1] = G[q, C]


@njit(cache=True, nogil=True)
def _row_medians(G, out, a, b):
    """out[a, b, :] = the medians of the 27 values G[:, c .. c+2] (the network below)."""
    C = out.shape[2]
    for c in range(C):
        v0 = G[0, c + 0]
        v1 = G[1, c + 0]
        v2 = G[2, c + 0]
        v3 = G[3, c + 0]
        v4 = G[4, c + 0]
        v5 = G[5, c + 0]
        v6 = G[6, c + 0]
        v7 = G[7, c + 0]
        v8 = G[8, c + 0]
        v9 = G[0, c + 1]
        v10 = G[1, c + 1]
        v11 = G[2, c + 1]
        v12 = G[3, c + 1]
        v13 = G[4, c + 1]
        v14 = G[5, c + 1]
        v15 = G[6, c + 1]
        v16 = G[7, c + 1]
        v17 = G[8, c + 1]
        v18 = G[0, c + 2]
        v19 = G[1, c + 2]
        v20 = G[2, c + 2]
        v21 = G[3, c + 2]
        v22 = G[4, c + 2]
        v23 = G[5, c + 2]
        v24 = G[6, c + 2]
        v25 = G[7, c + 2]
        v26 = G[8, c + 2]
        s0 = v2 if v2 < v3 else v3
        t0 = v3 if v2 < v3 else v2
        s1 = v1 if v1 < s0 else s0
        t1 = s0 if v1 < s0 else v1
        s2 = t0 if t0 < v4 else v4
        t2 = v4 if t0 < v4 else t0
        s3 = v8 if v8 < v9 else v9
        t3 = v9 if v8 < v9 else v8
        s4 = v6 if v6 < s3 else s3
        t4 = s3 if v6 < s3 else v6
        s5 = v7 if v7 < t4 else t4
        t5 = t4 if v7 < t4 else v7
        s6 = v10 if v10 < v12 else v12
        t6 = v12 if v10 < v12 else v10
        s7 = v11 if v11 < v13 else v13
        t7 = v13 if v11 < v13 else v11
        s8 = s7 if s7 < t6 else t6
        t8 = t6 if s7 < t6 else s7
        s9 = t5 if t5 < t8 else t8
        t9 = t8 if t5 < t8 else t5
        s10 = s9 if s9 < s6 else s6
        t10 = s6 if s9 < s6 else s9
        s11 = s5 if s5 < s8 else s8
        t11 = s8 if s5 < s8 else s5
        s12 = t3 if t3 < t7 else t7
        t12 = t7 if t3 < t7 else t3
        s13 = s12 if s12 < t11 else t11
        t13 = t11 if s12 < t11 else s12
        s14 = s11 if s11 < s10 else s10
        t14 = s10 if s11 < s10 else s11
        s15 = s13 if s13 < t10 else t10
        t15 = t10 if s13 < t10 else s13
        s16 = t13 if t13 < t9 else t9
        t16 = t9 if t13 < t9 else t13
        s17 = t1 if t1 < t15 else t15
        t17 = t15 if t1 < t15 else t1
        t18 = s4 if s17 < s4 else s17
        t19 = t14 if v0 < t14 else v0
        s20 = t2 if t2 < t16 else t16
        t20 = t16 if t2 < t16 else t2
        s21 = s20 if s20 < t19 else t19
        t21 = t19 if s20 < t19 else s20
        s22 = s21 if s21 < t18 else t18
        t22 = t18 if s21 < t18 else s21
        s23 = t21 if t21 < t17 else t17
        t23 = t17 if t21 < t17 else t21
        s24 = s2 if s2 < s16 else s16
        t24 = s16 if s2 < s16 else s2
        s25 = s24 if s24 < s14 else s14
        t25 = s14 if s24 < s14 else s24
        s26 = s1 if s1 < s15 else s15
        t26 = s15 if s1 < s15 else s1
        s27 = v5 if v5 < t26 else t26
        t27 = t26 if v5 < t26 else v5
        t28 = s25 if s26 < s25 else s26
        s29 = s27 if s27 < t25 else t25
        t29 = t25 if s27 < t25 else s27
        s30 = t27 if t27 < t24 else t24
        t30 = t24 if t27 < t24 else t27
        s31 = t28 if t28 < s22 else s22
        t31 = s22 if t28 < s22 else t28
        s32 = s29 if s29 < t22 else t22
        t32 = t22 if s29 < t22 else s29
        s33 = t29 if t29 < s23 else s23
        t33 = s23 if t29 < s23 else t29
        s34 = s30 if s30 < t23 else t23
        t34 = t23 if s30 < t23 else s30
        s35 = t30 if t30 < t20 else t20
        t35 = t20 if t30 < t20 else t30
        s36 = v14 if v14 < v15 else v15
        t36 = v15 if v14 < v15 else v14
        s37 = t36 if t36 < v16 else v16
        t37 = v16 if t36 < v16 else t36
        s38 = v20 if v20 < v21 else v21
        t38 = v21 if v20 < v21 else v20
        s39 = v19 if v19 < s38 else s38
        t39 = s38 if v19 < s38 else v19
        s40 = s36 if s36 < v18 else v18
        t40 = v18 if s36 < v18 else s36
        s41 = t37 if t37 < t39 else t39
        t41 = t39 if t37 < t39 else t37
        s42 = s41 if s41 < t40 else t40
        t42 = t40 if s41 < t40 else s41
        s43 = s37 if s37 < s39 else s39
        t43 = s39 if s37 < s39 else s37
        s44 = v17 if v17 < t38 else t38
        t44 = t38 if v17 < t38 else v17
        s45 = s44 if s44 < t43 else t43
        t45 = t43 if s44 < t43 else s44
        s46 = s43 if s43 < s42 else s42
        t46 = s42 if s43 < s42 else s43
        s47 = s45 if s45 < t42 else t42
        t47 = t42 if s45 < t42 else s45
        s48 = t45 if t45 < t41 else t41
        t48 = t41 if t45 < t41 else t45
        s49 = v22 if v22 < v24 else v24
        t49 = v24 if v22 < v24 else v22
        s50 = v23 if v23 < v25 else v25
        t50 = v25 if v23 < v25 else v23
        s51 = s50 if s50 < t49 else t49
        t51 = t49 if s50 < t49 else s50
        s52 = t47 if t47 < v26 else v26
        t52 = v26 if t47 < v26 else t47
        s53 = s52 if s52 < s49 else s49
        t53 = s49 if s52 < s49 else s52
        s54 = t48 if t48 < t51 else t51
        t54 = t51 if t48 < t51 else t48
        s55 = t46 if t46 < s53 else s53
        t55 = s53 if t46 < s53 else t46
        s56 = s54 if s54 < t53 else t53
        t56 = t53 if s54 < t53 else s54
        s57 = t54 if t54 < t52 else t52
        s58 = s48 if s48 < s51 else s51
        t58 = s51 if s48 < s51 else s48
        s59 = t44 if t44 < t50 else t50
        s60 = s47 if s47 < s58 else s58
        t60 = s58 if s47 < s58 else s47
        s61 = s59 if s59 < t58 else t58
        t61 = t58 if s59 < t58 else s59
        s62 = s60 if s60 < t55 else t55
        t62 = t55 if s60 < t55 else s60
        s63 = t60 if t60 < s56 else s56
        t63 = s56 if t60 < s56 else t60
        s64 = s61 if s61 < t56 else t56
        t64 = t56 if s61 < t56 else s61
        s65 = t61 if t61 < s57 else s57
        s66 = t32 if t32 < t64 else t64
        t67 = s40 if s66 < s40 else s66
        s68 = t34 if t34 < t62 else t62
        t69 = t67 if s68 < t67 else s68
        t70 = s55 if t33 < s55 else t33
        t71 = t63 if t31 < t63 else t31
        s72 = t35 if t35 < t71 else t71
        s73 = s72 if s72 < t70 else t70
        t74 = t69 if s73 < t69 else s73
        s75 = s33 if s33 < s65 else s65
        t76 = s46 if s75 < s46 else s75
        t77 = s63 if s31 < s63 else s31
        s78 = s35 if s35 < t77 else t77
        t79 = t76 if s78 < t76 else s78
        t80 = s62 if s34 < s62 else s34
        t81 = s64 if s32 < s64 else s32
        s82 = t12 if t12 < t81 else t81
        s83 = s82 if s82 < t80 else t80
        s84 = s83 if s83 < t79 else t79
        s85 = s84 if s84 < t74 else t74
        out[a, b, c] = s85


@njit(cache=True, nogil=True, parallel=True)
def median27(img, out):
    """``out`` = the 3×3×3 median of ``img`` (both (A, B, C), same float dtype), edge-clamped;
    a 2D image passed as (1, H, W) gets its 3×3 median (the clamp repeats its one plane)."""
    A, B, C = img.shape
    n_b = (B + _ROWS - 1) // _ROWS
    for t in prange(A * n_b):
        a = t // n_b
        b0 = (t % n_b) * _ROWS
        b1 = min(b0 + _ROWS, B)
        T = np.empty((3, b1 - b0 + 2, C), img.dtype)
        G = np.empty((9, C + 2), img.dtype)
        _column_triples(img, a, b0, b1, T)
        for b in range(b0, b1):
            _row_grids(T, b - b0 + 1, G)
            _row_medians(G, out, a, b)
