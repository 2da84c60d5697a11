"""``"adaptive-walk"``: the ``"adaptive"`` flood, its boundary band re-decided by a random walk.

Why (docs/grow.md, "Why the random walker wins on the atlases" and "A walk on the boundary band
where several objects touch"): on the atlases — several small objects that touch with no
intensity border between them — the random walker's smoothness prior takes corrections better
than the flood, which gives object rims to the background (83–99 % of those errors within two
voxels of a boundary).  GROWRW's walk on the flood's boundary band (session 6, code at b629db5)
gained where many objects touch and lost where one object sits in the background (lesions, two
tissues).  So the walk runs only when at least :data:`MIN_OBJECTS` object values are seeded;
with fewer it is the ``"adaptive"`` grow voxel for voxel.

The walk (Grady's random walker, solved only on the band): the band is the voxels on a face
between two different flood labels and those within ``WIDTH`` − 1 voxels of one, less the
seeds and the locked voxels; the rest of the flood's labels are its Dirichlet boundary; edge
weights between 6-neighbours are ``exp(-(ΔI / SCALE)²) + 1e-6`` on the flood's own smoothed
intensity in noise steps.  Each label's system is solved (numba Jacobi-PCG) on the band voxels
within ``WIDTH + 1`` of it in its bounding box; a band voxel takes the label of highest
probability.  It is a deterministic function of the flood's labels and the cached features, so
a continued front gives the continued flood, walked, and a full re-grow what a fresh grower
gives.  Seeds are fixed: they never change label.

>>> import numpy as np
>>> lab = np.zeros((1, 1, 12), np.int32); lab[..., 4:] = 1          # flood boundary at 4
>>> img = np.zeros((1, 1, 12), np.float32); img[..., 8:] = 50.0    # the edge is at 8
>>> fixed = np.zeros(lab.shape, bool); fixed[..., 0] = fixed[..., -1] = True
>>> refine_band(lab, fixed, img, width=5, scale=2.0)[0, 0].tolist()
[0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1]
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy import ndimage as ndi

from .grow_kernels import FREE

BASE = "adaptive"
# Chosen on tuning-7 only (the 33 seen cases; adaptive beside each variant in one process,
# round 0 / round 5 / drops, adaptive 0.6849 / 0.7928 / 38; docs/grow.md "A walk on the
# boundary band where several objects touch"): width 1 / scale 1.5 0.6884 / 0.8019 / 42, width 1
# / 2 0.6885 / 0.8058 / 41, width 1 / 1 0.6872 / 0.8039 / 39, width 2 / 2 0.6779 / 0.8081 / 43,
# width 2 / 1.5 0.6815 / 0.8093 / 36, **width 2 / 1 0.6830 / 0.8101 / 35**, width 2 / 0.7
# 0.6844 / 0.8047 / 39, width 3 / 1.5 0.6681 / 0.8048 / 33.  Two objects walked too (MIN_OBJECTS
# 2, width 2 / 1): 0.6786 / 0.8037 / 36 — MNI grey/white falls 0.821 -> 0.604 (the walk hands the
# thin grey ribbon to the white matter, GROWRW's finding again).
MIN_OBJECTS = 3   # object values seeded (background excluded) before the walk runs
WIDTH = 2         # band half-width in voxels
SCALE = 1.0       # intensity step (noise steps) at which an edge's weight falls to 1/e
OBJECT_FACES_ONLY = False   # True: faces touching the background are not walked


def boundary_band(labels, width, skip=None):
    """Voxels within ``width`` voxels (chessboard) of a face between two different labels
    (faces that touch label ``skip`` left out, if given)."""
    edge = np.zeros(labels.shape, bool)
    for axis in range(labels.ndim):
        lo = [slice(None)] * labels.ndim
        hi = [slice(None)] * labels.ndim
        lo[axis], hi[axis] = slice(None, -1), slice(1, None)
        a, b = labels[tuple(lo)], labels[tuple(hi)]
        differ = a != b
        if skip is not None:
            differ &= (a != skip) & (b != skip)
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


def refine_band(labels, fixed, intensity, *, width=1, scale=2.0, tol=1e-3, maxiter=300,
                skip=None):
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
    skip : int, optional
        A label (the background's index) whose faces are not walked: only faces between two
        other labels make the band.

    Returns
    -------
    ndarray like ``labels``; voxels outside the band, fixed ones and unlabelled ones unchanged.

    Each label's walk is solved only where it can matter: on the band voxels within
    ``width + 1`` voxels of that label, inside the label's bounding box (so a voxel takes part
    in the systems of the two or three labels around it, not in all of them).  A band voxel
    takes the label of highest probability (the lowest index on a tie).
    """
    shape = labels.shape
    band = boundary_band(labels, width, skip) & ~fixed & (labels >= 0)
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


def walks(values, background) -> bool:
    """Whether a grow with these seed values re-decides its band: at least
    :data:`MIN_OBJECTS` object values (the background value excluded)."""
    return len([v for v in values if background is None or int(v) != int(background)]) \
        >= MIN_OBJECTS


class WalkGrow:
    """The ``"adaptive-walk"`` grow body: one ``"adaptive"`` grower, then :func:`refine_band`
    on its labels where :func:`walks` says so.

    ``grower_class`` is :class:`.grow.SeedGrower` (passed in: this module does not import
    :mod:`.grow`); ``options`` are the adaptive options it reads."""

    def __init__(self, grower_class, image, *, spacing=None, mask=None, options=None):
        opts = {k: v for k, v in (options or {}).items() if v is not None}
        self.base = grower_class(image, spacing=spacing, mask=mask, method=BASE, **opts)

    @property
    def last_was_incremental(self):
        """Whether the last grow continued the previous front."""
        return self.base.last_was_incremental

    def reset_front(self):
        self.base.reset_front()

    def grow(self, seeds, values, existing, *, background=None, labels=None, overwrite=False,
             progress=None, cancel=None, model_only=()):
        """The adaptive grow of ``seeds``, its band re-decided when :func:`walks` (``values``
        and ``existing`` as :meth:`.grow.SeedGrower.grow` checked them; the other arguments are
        its own)."""
        out = self.base.grow(seeds, background=background, labels=labels, overwrite=overwrite,
                             progress=progress, cancel=cancel, model_only=model_only)
        if not walks(values, background):
            return out
        base, run = self.base, self.base._last
        grid = base._grid
        fixed = (run["state"] != FREE).reshape(grid)
        skip = None
        if OBJECT_FACES_ONLY and background is not None:
            skip = int(np.searchsorted(run["values"], background))
        label = refine_band(run["label"].reshape(grid), fixed, base._ir[:, 0].reshape(grid),
                            width=WIDTH, scale=SCALE, skip=skip)
        return base._compose(run, label.ravel(), seeds, existing, background)


def body_for(grower, image, *, spacing, mask, options):
    """The ``"adaptive-walk"`` body of ``grower`` (a :class:`.grow.SeedGrower`)."""
    return WalkGrow(type(grower), image, spacing=spacing, mask=mask, options=options)
