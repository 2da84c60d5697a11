"""Phase 1.3's texture feature: the diagonal busyness factor (paper eq. 3, Fig. 9)."""

from __future__ import annotations

import numpy as np

from . import _kernels
from .errors import SegmentationError


def busyness_factor(image) -> np.ndarray:
    """DF = Σ |C − x_i| over the diagonal neighbours of every pixel/voxel.

    2D: the 4 diagonal neighbours (top-left, top-right, bottom-left, bottom-right; Fig. 9).
    3D: the 8 corner neighbours of the 3×3×3 cube.  Borders are edge-clamped (a missing
    neighbour counts as the nearest voxel inside).

    Parameters
    ----------
    image : ndarray, 2D or 3D, grey

    Returns
    -------
    ndarray of float32, same shape.

    Examples
    --------
    >>> img = np.zeros((3, 3)); img[1, 1] = 1.0
    >>> float(busyness_factor(img)[1, 1])
    4.0
    """
    arr = np.asarray(image)
    if arr.ndim not in (2, 3) or arr.size == 0:
        raise SegmentationError(f"busyness_factor: expected a non-empty 2D or 3D grey array, "
                                f"got shape {arr.shape}")
    img3 = np.ascontiguousarray(arr, dtype=np.float32).reshape((1,) * (3 - arr.ndim) + arr.shape)
    out = np.empty_like(img3)
    _kernels.busyness(img3, out, arr.ndim == 2)
    return out.reshape(arr.shape)
