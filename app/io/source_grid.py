"""The grid a volume was stored on, kept so that label outputs go back onto it.

Every reader's data is reordered/flipped to RAS+ on load (:func:`tagcast.io.geometry.to_canonical`).
A label file written from that canonical array would have a RAS affine and flipped array order:
tools that require a mask to share its image's geometry (pyradiomics, nnU-Net's dataset checks,
any array-level script) then refuse or misalign it.  TotalSegmentator and 3D Slicer write masks
on the image's own grid; so does tagcast: :func:`grid_of_raw` records the stored grid on load
(``metadata["source_grid"]``) and :meth:`SourceGrid.to_source` undoes the reorientation on write
(same shape, array order, affine, NIfTI qform/sform codes, NRRD space).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from nibabel import orientations as _ornt

_RAS_ORNT = np.array([[0, 1], [1, 1], [2, 1]], float)


@dataclass(frozen=True, eq=False)
class SourceGrid:
    """The stored grid of a volume and how its canonical (RAS+) array was made from it.

    Attributes
    ----------
    shape, affine : the stored spatial shape and its voxel → RAS mm affine (as read).
    canonical_shape, canonical_affine : the same grid after :func:`to_canonical`.
    format : the reader's format name ("NIfTI", "NRRD", …).
    header : format details a writer of the same format restores: for NIfTI ``qform``/``sform``
        (4×4, file units), ``qform_code``/``sform_code``, ``xyz_unit``; for NRRD ``nrrd_space``.
    """

    shape: tuple
    affine: np.ndarray
    canonical_shape: tuple
    canonical_affine: np.ndarray
    format: str = ""
    header: dict = field(default_factory=dict)

    @property
    def reoriented(self) -> bool:
        """True when canonicalisation changed the array order (a permutation or a flip)."""
        return not np.array_equal(_ornt.io_orientation(self.affine), _RAS_ORNT)

    def holds(self, shape, affine) -> bool:
        """True when an array of ``shape`` with ``affine`` lies on this grid's canonical form."""
        from tagcast.io.geometry import grids_match

        return len(shape) >= 3 and grids_match(tuple(shape)[:3], affine, self.canonical_shape,
                                               self.canonical_affine)

    def to_source(self, data: np.ndarray) -> np.ndarray:
        """``data`` (canonical order, spatial axes first) back in the stored array order."""
        ornt = _ornt.io_orientation(self.affine)
        if np.array_equal(ornt, _RAS_ORNT):
            return data
        back = _ornt.ornt_transform(_RAS_ORNT, ornt)
        out = _ornt.apply_orientation(np.asarray(data), back)
        assert out.shape[:3] == tuple(self.shape), (out.shape, self.shape)
        return np.ascontiguousarray(out)


def grid_of_raw(raw, canonical_shape, canonical_affine) -> SourceGrid:
    """The :class:`SourceGrid` of a reader's :class:`~tagcast.io.validation.RawImage`."""
    meta = raw.metadata
    header = {k: meta[k] for k in ("nifti_qform", "nifti_sform", "nifti_qform_code",
                                   "nifti_sform_code", "nifti_xyz_unit", "nrrd_space")
              if meta.get(k) is not None}
    return SourceGrid(shape=tuple(int(s) for s in np.shape(raw.data)[:3]),
                      affine=np.array(raw.affine, float),
                      canonical_shape=tuple(int(s) for s in canonical_shape[:3]),
                      canonical_affine=np.array(canonical_affine, float),
                      format=str(meta.get("format", "")), header=header)


def on_source_grid(data: np.ndarray, affine, metadata: dict):
    """``(data, affine, grid)`` for writing: the stored grid's array order and affine when
    ``metadata["source_grid"]`` holds a grid that ``data``/``affine`` lie on (canonically),
    else the arguments as given and ``grid`` None (new labels on another grid keep theirs)."""
    grid = metadata.get("source_grid") if metadata else None
    if not isinstance(grid, SourceGrid) or np.ndim(data) != 3 or not grid.holds(np.shape(data), affine):
        return data, affine, None
    return grid.to_source(data), grid.affine.copy(), grid
