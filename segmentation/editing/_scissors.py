"""Scissors: cut objects inside or outside a freehand outline drawn in a slice view (extruded
along the slice normal, or within that slice only) or in a 3D view (through its camera)."""

from __future__ import annotations

import numpy as np

from . import _validate as v

OPERATIONS = ("erase_inside", "erase_outside", "fill_inside", "fill_outside")


def _outline(outline) -> np.ndarray:
    try:
        pts = np.asarray(outline, dtype=float)
    except (TypeError, ValueError):
        raise v.EditingError("outline must be a sequence of (x, y) points") from None
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
        raise v.EditingError(f"outline must be 3 or more (x, y) points, an (N, 2) array; got shape "
                             f"{pts.shape}")
    if not np.isfinite(pts).all():
        raise v.EditingError("outline has NaN or infinite points")
    return pts


def _projection(projection) -> np.ndarray:
    """Rows giving screen x, y and w from voxel (i, j, k, 1): a 3×4 matrix, or the x, y and w rows
    of a 4×4 model-view-projection matrix."""
    p = np.asarray(projection, dtype=float)
    if p.shape == (4, 4):
        p = p[[0, 1, 3]]
    if p.shape != (3, 4) or not np.isfinite(p).all():
        raise v.EditingError(f"projection must be a finite 3×4 or 4×4 matrix, got shape {p.shape}")
    return p


def _slice_region(shape, pts, axis: int, index) -> np.ndarray:
    """Voxels whose centre lies inside the outline drawn in the plane across ``axis`` (the
    outline's x, y are the indices along the two other axes, in order)."""
    from skimage.draw import polygon2mask

    plane = tuple(n for a, n in enumerate(shape) if a != axis)
    flat = polygon2mask(plane, pts)
    region = np.zeros(shape, bool)
    sl = [slice(None)] * len(shape)
    if index is None:
        region[...] = np.expand_dims(flat, axis)
    else:
        sl[axis] = int(index)
        region[tuple(sl)] = flat
    return region


class _ScreenMask:
    """Inside-the-outline tests for many points at once: the outline rasterised on a grid of
    cells (:data:`GRID` across its larger side) answers for points in cells the outline does
    not touch; points in the cells its edges pass through (and their neighbours) get the exact
    point-in-polygon test.  The same answer as testing every point exactly, in about one
    table lookup per point — a 512³ cut no longer runs the polygon test 134 M times."""

    GRID = 512

    def __init__(self, pts: np.ndarray):
        from scipy import ndimage as ndi
        from skimage.draw import line, polygon2mask

        self.pts = pts
        self.lo = pts.min(axis=0)
        extent = float(np.max(pts.max(axis=0) - self.lo))
        self.scale = self.GRID / extent if extent > 0 else 1.0
        cells = np.floor((pts - self.lo) * self.scale).astype(int)
        self.shape = tuple(int(n) + 2 for n in cells.max(axis=0))
        # cell (r, c) covers [r, r+1) × [c, c+1) in scaled units: its centre is r + 0.5
        self.inside = polygon2mask(self.shape, (pts - self.lo) * self.scale - 0.5)
        edge = np.zeros(self.shape, bool)
        for (r0, c0), (r1, c1) in zip(cells, np.roll(cells, -1, axis=0)):
            rr, cc = line(r0, c0, r1, c1)
            edge[rr, cc] = True
        self.exact = ndi.binary_dilation(edge, np.ones((3, 3), bool))

    def contains(self, xy: np.ndarray) -> np.ndarray:
        from skimage.measure import points_in_poly

        cell = np.floor((xy - self.lo) * self.scale).astype(np.int64)
        ok = ((cell >= 0) & (cell < np.asarray(self.shape))).all(axis=1)
        out = np.zeros(len(xy), bool)
        r, c = cell[ok, 0], cell[ok, 1]
        out[ok] = self.inside[r, c]
        near = np.flatnonzero(ok)[self.exact[r, c]]
        if near.size:
            out[near] = points_in_poly(xy[near], self.pts)
        return out


def _projected_region(shape, pts, proj: np.ndarray) -> np.ndarray:
    """Voxels (3D) whose centre projects inside the outline (in front of the camera, w > 0)."""
    screen = _ScreenMask(pts)
    region = np.zeros(shape, bool)
    j, k = np.meshgrid(np.arange(shape[1]), np.arange(shape[2]), indexing="ij")
    ones = np.ones(j.size)
    for i in range(shape[0]):   # slab by slab: a few MB of coordinates at a time
        ijk1 = np.stack([np.full(j.size, i), j.ravel(), k.ravel(), ones])
        x, y, w = proj @ ijk1
        front = w > 1e-12
        inside = np.zeros(j.size, bool)
        if front.any():
            inside[front] = screen.contains(np.stack([x[front] / w[front], y[front] / w[front]], 1))
        region[i] = inside.reshape(j.shape)
    return region


def scissors(labels, outline, *, value=None, operation="erase_inside", axis=None, index=None,
             projection=None, overwrite=False):
    """Erase or fill the voxels inside (or outside) a closed outline.

    The outline is given either in a slice view — ``axis`` (the slice normal: 0, 1 or 2), the
    outline's points as (index along the first other axis, index along the second), cut through
    every slice (Slicer's unlimited depth) or only slice ``index`` — or in a 3D view:
    ``projection`` maps voxel indices (i, j, k, 1) to screen (x, y, w) and the outline is in
    those screen coordinates (x/w, y/w); a voxel is cut when its centre projects inside.

    Parameters
    ----------
    labels : ndarray of int (3D; 2D with ``axis`` only)
    outline : (N, 2) array_like
        The closed freehand outline (N ≥ 3).
    value : int, optional
        Erase: the object to cut (default every object).  Fill: the object to fill (required).
    operation : {"erase_inside", "erase_outside", "fill_inside", "fill_outside"}
    axis, index : int, optional
        The slice view's normal axis and, to cut one slice only, the slice.
    projection : 3×4 or 4×4 array_like, optional
        Voxel-to-screen matrix of a 3D view (instead of ``axis``).
    overwrite : bool
        Fill over other objects too (default: only background is filled).

    Returns
    -------
    ndarray
        New labels.

    Examples
    --------
    >>> import numpy as np
    >>> lab = np.ones((3, 6, 6), np.uint8)
    >>> cut = scissors(lab, [(0, 0), (0, 2.5), (2.5, 2.5), (2.5, 0)], axis=0)
    >>> int((cut == 0).sum()), bool(cut[:, :3, :3].any())       # a 3×3 hole through every slice
    (27, False)
    >>> int((scissors(lab, [(0, 0), (0, 2.5), (2.5, 2.5), (2.5, 0)], axis=0, index=1) == 0).sum())
    9
    """
    lab = v.check_labels(labels)
    op = v.check_choice(operation, OPERATIONS, "operation")
    pts = _outline(outline)
    if (axis is None) == (projection is None):
        raise v.EditingError("give either axis= (an outline in a slice view) or projection= "
                             "(an outline in a 3D view)")
    if axis is not None:
        if isinstance(axis, bool) or not isinstance(axis, (int, np.integer)) or not 0 <= axis < lab.ndim:
            raise v.EditingError(f"axis must be 0 … {lab.ndim - 1} for labels of shape {lab.shape}, "
                                 f"got {axis!r}")
        if index is not None and (not isinstance(index, (int, np.integer)) or not
                                  0 <= index < lab.shape[axis]):
            raise v.EditingError(f"index must be a slice 0 … {lab.shape[axis] - 1} along axis "
                                 f"{axis}, got {index!r}")
        region = _slice_region(lab.shape, pts, int(axis), index)
    else:
        if lab.ndim != 3:
            raise v.EditingError(f"projection= needs 3D labels, got shape {lab.shape}")
        region = _projected_region(lab.shape, pts, _projection(projection))
    if op.endswith("outside"):
        region = ~region
    if op.startswith("erase"):
        target = (lab != 0) if value is None else (lab == v.check_value(lab, value))
        out = lab.copy()
        out[region & target] = 0
        return out
    if value is None:
        raise v.EditingError(f"{op} needs value=: the object to fill")
    val = v.check_value(lab, value, present=False)
    out = v.widened(lab, val)
    out[region & ((lab != val) if overwrite else (lab == 0))] = val
    return out
