"""Random-walker refinement of a grown label map, solved only in the band around its boundaries.

The flood of :mod:`.grow` gives every voxel to the object with the cheapest path; a corrective
stroke then wins only the voxels nearer to it (in path cost) than to the object's other seeds.
This module re-decides the voxels within ``width`` voxels of a label boundary by Grady's random
walker: the probability that a walk started at the voxel reaches each label first, with the
flood's labels outside the band (and every seed, locked or unlabelled voxel) as the fixed
boundary values and edge weights ``exp(-(ΔI / scale)²)`` on the smoothed intensity.  It is a
deterministic function of the flood's labels and the cached features, so a fresh grow and the
viewer's exact re-grow stay equal voxel for voxel.

>>> import numpy as np
>>> lab = np.zeros((1, 1, 12), np.int32); lab[..., 4:] = 1          # flood boundary at 4
>>> img = np.zeros((1, 1, 12), np.float32); img[..., 8:] = 50.0    # the edge is at 8
>>> fixed = np.zeros(lab.shape, bool); fixed[..., 0] = fixed[..., -1] = True
>>> refine_band(lab, fixed, img, width=5, scale=2.0)[0, 0].tolist()
[0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1]
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi
from numba import njit


def boundary_band(labels, width):
    """Voxels within ``width`` voxels (chessboard) of a face between two different labels."""
    edge = np.zeros(labels.shape, bool)
    for axis in range(labels.ndim):
        lo = [slice(None)] * labels.ndim
        hi = [slice(None)] * labels.ndim
        lo[axis], hi[axis] = slice(None, -1), slice(1, None)
        differ = labels[tuple(lo)] != labels[tuple(hi)]
        edge[tuple(lo)] |= differ
        edge[tuple(hi)] |= differ
    if width > 1:
        edge = ndi.binary_dilation(edge, np.ones((3,) * labels.ndim, bool),
                                   iterations=int(width) - 1)
    return edge


@njit(cache=True)
def _system(shape, inside, lab, inten, value, inv_scale2):
    """The walker's system for label ``value`` on the ``inside`` voxels of a box (flat, C
    order): per unknown its 6 neighbours among the unknowns (-1: none) with their edge weights,
    its degree, the pull of fixed neighbours of that label, and the flood's indicator."""
    n = inside.size
    pos = np.full(n, -1, np.int64)
    k = 0
    for i in range(n):
        if inside[i]:
            pos[i] = k
            k += 1
    nb = np.full((k, 6), -1, np.int64)
    wt = np.zeros((k, 6))
    deg = np.zeros(k)
    rhs = np.zeros(k)
    start = np.zeros(k)
    unknown = np.empty(k, np.int64)
    s1, s2 = shape[1] * shape[2], shape[2]
    for i in range(n):
        u = pos[i]
        if u < 0:
            continue
        unknown[u] = i
        if lab[i] == value:
            start[u] = 1.0
        z, rem = divmod(i, s1)
        y, x = divmod(rem, s2)
        for d in range(6):
            axis, step = d // 2, 1 if d % 2 else -1
            c = (z, y, x)[axis] + step
            if c < 0 or c >= shape[axis]:
                continue
            j = i + step * (s1, s2, 1)[axis]
            if lab[j] < 0:
                continue            # unlabelled voxels do not conduct
            diff = inten[i] - inten[j]
            w = np.exp(-diff * diff * inv_scale2) + 1e-6
            deg[u] += w
            if pos[j] >= 0:
                nb[u, d] = pos[j]
                wt[u, d] = w
            elif lab[j] == value:
                rhs[u] += w
    return unknown, nb, wt, deg, rhs, start


@njit(cache=True)
def _apply(nb, wt, deg, x, out):
    for u in range(x.size):
        acc = deg[u] * x[u]
        for d in range(6):
            v = nb[u, d]
            if v >= 0:
                acc -= wt[u, d] * x[v]
        out[u] = acc


@njit(cache=True)
def _pcg(nb, wt, deg, rhs, x, tol, maxiter):
    """Conjugate gradients with the Jacobi preconditioner, from ``x`` (in place)."""
    n = x.size
    bnorm = np.sqrt(np.sum(rhs * rhs))
    if bnorm == 0.0:
        x[:] = 0.0
        return 0
    ax = np.empty(n)
    _apply(nb, wt, deg, x, ax)
    r = rhs - ax
    z = r / deg
    p = z.copy()
    rz = np.sum(r * z)
    for it in range(maxiter):
        if np.sqrt(np.sum(r * r)) <= tol * bnorm:
            return it
        _apply(nb, wt, deg, p, ax)
        alpha = rz / np.sum(p * ax)
        x += alpha * p
        r -= alpha * ax
        z = r / deg
        rz_new = np.sum(r * z)
        p = z + (rz_new / rz) * p
        rz = rz_new
    return maxiter


def refine_band(labels, fixed, intensity, *, width=1, scale=2.0, tol=1e-3, maxiter=300):
    """Labels with the band around the boundaries re-decided by a random walker.

    Parameters
    ----------
    labels : ndarray of int, 3D
        The flood's labels as indices ≥ 0 (-1 = none: kept as it is, does not conduct).
    fixed : ndarray of bool
        Voxels that keep their label (seeds, locked voxels).
    intensity : ndarray of float
        The smoothed image in noise steps (what the edge weights compare).
    width : int
        Band half-width in voxels (1: the voxels on a face between two labels).
    scale : float
        Intensity step (noise steps) at which an edge's weight falls to 1/e.
    tol, maxiter : the conjugate gradients' relative residual and iteration cap.

    Returns
    -------
    ndarray like ``labels``; voxels outside the band, fixed ones and unlabelled ones unchanged.

    Each label's walk is solved only where it can matter: on the band voxels within
    ``width + 1`` voxels of that label, inside the label's bounding box (so a voxel takes part
    in the systems of the two or three labels around it, not in all of them).  A band voxel
    takes the label of highest probability (the lowest index on a tie).
    """
    shape = labels.shape
    band = boundary_band(labels, width) & ~fixed & (labels >= 0)
    if not band.any():
        return labels
    best_p = np.full(labels.size, -1.0)
    best_l = labels.ravel().copy()
    pad = int(width) + 2
    cube = np.ones((3,) * labels.ndim, bool)
    flat_index = np.arange(labels.size).reshape(shape)
    for value, box in enumerate(ndi.find_objects(labels + 1)):
        if box is None:
            continue
        box = tuple(slice(max(s.start - pad, 0), min(s.stop + pad, n))
                    for s, n in zip(box, shape))
        sub_lab = labels[box]
        near = ndi.binary_dilation(sub_lab == value, cube, iterations=int(width) + 1)
        inside = band[box] & near
        if not inside.any():
            continue
        sub_shape = np.asarray(sub_lab.shape, np.int64)
        unknown, nb, wt, deg, rhs, prob = _system(
            sub_shape, inside.ravel(), np.ascontiguousarray(sub_lab).ravel(),
            np.ascontiguousarray(intensity[box]).ravel(), value, 1.0 / (scale * scale))
        _pcg(nb, wt, deg, rhs, prob, tol, maxiter)
        at = flat_index[box].ravel()[unknown]
        better = prob > best_p[at]
        best_p[at[better]] = prob[better]
        best_l[at[better]] = value
    return np.where(band, best_l.reshape(shape), labels)
