"""Per-voxel shading normals from the smoothed membership of each voxel's own object (numba).

For voxel v with label L the normal is the 3³ Sobel gradient of the indicator ``labels == L``
at v — a derivative [-1, 0, 1] along one axis smoothed by [1, 2, 1] along the other two, i.e.
central differences of a smoothed membership, not raw ID differences (which give blocky facets).
It is stored as a unit vector in an RGB8 3D texture (``n · 0.5 + 0.5``; a zero gradient, deep
inside an object, is stored as 0 and decoded as "no normal").

Why precompute: on a CPU rasteriser every instruction of a branch runs for the whole SIMD group
whenever one lane takes it, so a 48-fetch membership gradient at each object entry cost ~8× the
whole unshaded frame.  One texel fetch per sample instead keeps shading cheap.  The texture holds
the gradient of *the voxel's own* object; at a sample whose nearest voxel belongs to the
neighbouring object the gradient points the other way, which two-sided lighting absorbs.  It
depends only on the labels (not on focus), so it is rebuilt only when labels change — for a
region edit only that region (plus the one-voxel Sobel margin).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True)
def _sobel_own_label(ids, x0, x1, y0, y1, z0, z1, out):
    nx, ny, nz = ids.shape
    s = (1.0, 2.0, 1.0)
    for i in prange(x0, x1):
        for j in range(y0, y1):
            for k in range(z0, z1):
                lab = ids[i, j, k]
                gx = 0.0
                gy = 0.0
                gz = 0.0
                for a in range(3):
                    ii = min(max(i + a - 1, 0), nx - 1)
                    for b in range(3):
                        jj = min(max(j + b - 1, 0), ny - 1)
                        for c in range(3):
                            kk = min(max(k + c - 1, 0), nz - 1)
                            if ids[ii, jj, kk] == lab:
                                gx += (a - 1) * s[b] * s[c]
                                gy += (b - 1) * s[a] * s[c]
                                gz += (c - 1) * s[a] * s[b]
                norm = (gx * gx + gy * gy + gz * gz) ** 0.5
                o = out[i - x0, j - y0, k - z0]
                if norm > 1e-6:
                    o[0] = np.uint8(min(max(round(gx / norm * 127.0 + 128.0), 1.0), 255.0))
                    o[1] = np.uint8(min(max(round(gy / norm * 127.0 + 128.0), 1.0), 255.0))
                    o[2] = np.uint8(min(max(round(gz / norm * 127.0 + 128.0), 1.0), 255.0))
                else:
                    o[0] = 0
                    o[1] = 0
                    o[2] = 0


def membership_normals(ids: np.ndarray, region: tuple[slice, slice, slice] | None = None) -> np.ndarray:
    """(X, Y, Z, 3) uint8 encoded normals of ``ids`` (or of the block ``region`` of it).

    Encoding: component c stored as ``round(n_c · 127 + 128)``; (0, 0, 0) means no gradient.
    The gradient points towards increasing membership of the voxel's own object (inwards).

    >>> ids = np.zeros((4, 4, 4), np.uint8); ids[2:] = 1
    >>> membership_normals(ids)[1, 1, 1].tolist()  # label 0 at x=1: its membership grows to -x
    [1, 128, 128]
    """
    ids = np.ascontiguousarray(ids)
    if region is None:
        region = (slice(None),) * 3
    (x0, x1, _), (y0, y1, _), (z0, z1, _) = (s.indices(n) for s, n in zip(region, ids.shape))
    out = np.empty((max(x1 - x0, 0), max(y1 - y0, 0), max(z1 - z0, 0), 3), np.uint8)
    if out.size:
        _sobel_own_label(ids, x0, x1, y0, y1, z0, z1, out)
    return out
