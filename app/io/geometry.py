"""Geometry helpers shared by every loader: the one canonical orientation (RAS+).

Each format reader produces an array in the file's own axis order together with an affine that
maps those voxel indices to RAS millimetres.  :func:`to_canonical` then reorders and flips the
axes so that they run Right, Anterior, Superior — exactly what nibabel's
``as_closest_canonical`` does — so every consumer sees the same layout whatever the source.
DICOM and (often) NRRD describe positions in LPS; :data:`LPS_TO_RAS` converts.
"""

from __future__ import annotations

import numpy as np
from nibabel import orientations as _ornt

#: Multiply an LPS affine from the left to get the RAS affine of the same voxels.
LPS_TO_RAS = np.diag([-1.0, -1.0, 1.0, 1.0])


def orientation_code(affine: np.ndarray) -> str:
    """Three-letter orientation of the voxel axes, e.g. ``"RAS"`` or ``"LPS"``.

    Letter ``n`` says towards which anatomical direction array axis ``n`` increases.

    >>> orientation_code(np.diag([-1.0, -1.0, 1.0, 1.0]))
    'LPS'
    """
    codes = _ornt.aff2axcodes(np.asarray(affine, float))
    return "".join(c if c is not None else "?" for c in codes)


def spacing_from_affine(affine: np.ndarray) -> tuple[float, float, float]:
    """Millimetres per voxel along each array axis (lengths of the affine's columns)."""
    aff = np.asarray(affine, float)
    return tuple(float(v) for v in np.sqrt((aff[:3, :3] ** 2).sum(axis=0)))


def to_canonical(data: np.ndarray, affine: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Reorder/flip the first three axes of ``data`` to RAS+; return ``(data, affine)``.

    Follows nibabel's ``as_closest_canonical``: the closest axis permutation and flips, never a
    resampling, so an oblique scan keeps its (now diagonal-dominant) rotation in the affine.
    Memory-mapped data comes back as a *view* of the file (transposes and flips copy nothing),
    so a big volume is never copied whole; it may be non-contiguous (NIfTI data, x fastest, is
    Fortran-ordered) — consumers that need a layout ask for it (see :mod:`tagcast.model.layout`).
    In-memory data comes back C- or Fortran-contiguous (a flipped view is copied once).
    """
    from tagcast.model.volume import file_mapping

    aff = np.asarray(affine, float)
    ornt = _ornt.io_orientation(aff)
    # a contiguous view (C, or Fortran as a zarr read transposed to x, y, z gives) is kept as is
    def keep(a):
        if file_mapping(data) is not None or a.flags.c_contiguous or a.flags.f_contiguous:
            return a
        return np.ascontiguousarray(a)
    if np.array_equal(ornt, [[0, 1], [1, 1], [2, 1]]):
        return keep(data), aff.copy()
    out = _ornt.apply_orientation(data, ornt)
    new_aff = aff @ _ornt.inv_ornt_aff(ornt, data.shape[:3])
    return keep(out), new_aff


def format_affine(affine: np.ndarray) -> str:
    """One-line rendering of the 3×4 part of an affine, for error messages."""
    rows = ["[" + ", ".join(f"{v:.4g}" for v in row) + "]" for row in np.asarray(affine)[:3]]
    return "[" + ", ".join(rows) + "]"


def grids_match(shape_a, affine_a, shape_b, affine_b) -> bool:
    """True when two grids have the same shape and affines equal within a small tolerance.

    Tolerance: 1 % of the smallest voxel size (at least 1e-3 mm) on every affine entry — file
    formats store positions in float32 or as decimal strings, so bit equality is too strict.
    """
    if tuple(shape_a) != tuple(shape_b):
        return False
    a, b = np.asarray(affine_a, float), np.asarray(affine_b, float)
    spacing = min(min(spacing_from_affine(a)), min(spacing_from_affine(b)))
    tol = max(1e-3, 0.01 * spacing)
    return bool(np.all(np.abs(a - b) <= tol))
