"""The in-memory contract every loader returns and every consumer relies on.

3D volumes are held in ONE canonical orientation whatever the file format: RAS+, array axes in
x, y, z order, as nibabel's ``as_closest_canonical`` gives.  ``data[i, j, k]`` is the voxel at
index (i, j, k) and ``affine @ [i, j, k, 1]`` is its position in RAS millimetres; increasing i
moves towards the patient's Right, j towards Anterior, k towards Superior (the affine's rotation
part is diagonal-dominant with positive diagonal).  DICOM's LPS is converted on load.

2D images (for the segmentation backend's 2D mode) keep image convention: ``data`` is
(rows, cols) for grey or (rows, cols, channels) for colour, ``spacing`` has two entries and
``affine`` is a 3D affine that maps (col, row) onto a plane (identity scaled by spacing).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Volume:
    """A scalar 3D volume (or a 2D image) in canonical orientation.

    Attributes
    ----------
    data : ndarray
        3D: shape (X, Y, Z), RAS+ axis order.  2D: (rows, cols) or (rows, cols, channels).
        Values are in physical units where known (CT: Hounsfield units after rescale).
    spacing : tuple of float
        Millimetres per array axis (3 entries for 3D, 2 for 2D).
    affine : ndarray, shape (4, 4)
        Voxel index (i, j, k, 1) → RAS millimetres.
    source_orientation : str
        Orientation code of the file as stored, e.g. ``"LPS"`` or ``"RAS"`` ("" for 2D images).
    path : str or None
        Where it was loaded from (None for generated data).
    metadata : dict
        Whatever the format told us: ``modality``, ``units`` ("HU"), ``rescale_slope``,
        ``rescale_intercept``, ``series_uid``, ``warnings`` (list of str), ...
    """

    data: np.ndarray
    spacing: tuple[float, ...]
    affine: np.ndarray
    source_orientation: str = "RAS"
    path: str | None = None
    metadata: dict = field(default_factory=dict)

    @property
    def is_2d(self) -> bool:
        """True for a 2D image (grey or colour)."""
        return len(self.spacing) == 2

    @property
    def spatial_shape(self) -> tuple[int, ...]:
        """Shape without the channel axis."""
        return tuple(self.data.shape[: len(self.spacing)])

    @property
    def channel_axis(self) -> int | None:
        """-1 for a colour 2D image, else None."""
        return -1 if self.data.ndim > len(self.spacing) else None

    def value_range(self) -> tuple[float, float]:
        """(min, max) of the data as Python floats."""
        return float(np.min(self.data)), float(np.max(self.data))
