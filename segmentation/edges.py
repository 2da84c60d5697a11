"""Phase 1.5: Sobel edges (paper eqs. 5–8) with long-edge selection and aggregation.

The paper keeps "long and continuous" edges, ignores short discrete ones, and aggregates
"multiple discrete and short but closely adjacent" edges.  A plain threshold on the Sobel
magnitude gives thick bands (10–18 % of the voxels on our phantoms) that hurt the vote, so edges
here are *thin*:

1. Sobel gradient in 2D (eqs. 5–6; the printed eq. 6 has a sign typo in its last row, the
   standard kernel is used) or its 3×3×3 extension in 3D; magnitude (eq. 7) and direction
   (eq. 8, rounded to the nearest of the 8 / 26 lattice directions);
2. non-maximum suppression along that direction, then a threshold of ``threshold`` × the Otsu
   threshold of the magnitude;
3. aggregation: edge pieces within ``gap`` voxels of each other form one group (connected
   components of the edges dilated by ``gap``); groups with fewer than ``min_length`` edge
   voxels are dropped.  The kept mask is the thin edge voxels of the kept groups.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi

from . import _kernels
from .errors import SegmentationError


def sobel_magnitude(image) -> np.ndarray:
    """Sobel gradient magnitude (eq. 7), float32, same shape; borders edge-clamped.

    >>> img = np.zeros((5, 5)); img[:, 3:] = 1.0
    >>> np.round(sobel_magnitude(img)[2], 1).tolist()
    [0.0, 0.0, 4.0, 4.0, 0.0]
    """
    mag, _ = _gradient(image)
    return mag


def _gradient(image):
    arr = np.asarray(image)
    if arr.ndim not in (2, 3) or arr.size == 0:
        raise SegmentationError(f"sobel edges: expected a non-empty 2D or 3D grey array, got "
                                f"shape {arr.shape}")
    img3 = np.ascontiguousarray(arr, np.float32).reshape((1,) * (3 - arr.ndim) + arr.shape)
    mag = np.empty(img3.shape, np.float32)
    code = np.empty(img3.shape, np.uint8)
    _kernels.sobel_gradient(img3, mag, code, arr.ndim == 2)
    return mag.reshape(arr.shape), code.reshape(arr.shape)


def _otsu(values: np.ndarray, seed: int = 0) -> float:
    from skimage.filters import threshold_otsu

    v = values.reshape(-1)
    if v.size > 200_000:
        v = v[np.random.default_rng(seed).integers(0, v.size, 200_000)]
    if v.size == 0 or v.max() <= v.min():
        return float(v.max()) if v.size else 0.0
    return float(threshold_otsu(v))


def sobel_edges(image, *, threshold: float = 1.0, gap: int = 1, min_length: int = 10,
                mask=None) -> np.ndarray:
    """Thin, long Sobel edges as a bool array of the image's shape.

    Parameters
    ----------
    image : ndarray, 2D or 3D grey
    threshold : float — multiple of the Otsu threshold of the (non-zero) magnitude.
    gap : int — edge pieces at most this many voxels apart are aggregated (0 = no aggregation).
    min_length : int — aggregated groups with fewer edge voxels are dropped.
    mask : bool ndarray or None — only edges inside (the threshold is computed inside too).

    Examples
    --------
    >>> img = np.zeros((20, 20)); img[5:15, 5:15] = 1.0
    >>> e = sobel_edges(img, min_length=8)
    >>> bool(e[5:15, 4:6].any(axis=1).all()), bool(e[8:12, 8:12].any())   # left side; inside
    (True, False)
    """
    arr = np.asarray(image)
    mag, code = _gradient(arr)
    if mask is not None and np.asarray(mask).shape != arr.shape:
        raise SegmentationError(f"sobel_edges: mask shape {np.asarray(mask).shape} differs from "
                                f"image shape {arr.shape}")
    sel = mag[mask] if mask is not None else mag
    nz = sel[sel > 0]
    thr = _otsu(nz) * float(threshold) if nz.size else np.inf
    thin = np.empty(mag.shape, np.bool_)
    shape3 = (1,) * (3 - arr.ndim) + arr.shape
    _kernels.nonmax_edges(mag.reshape(shape3), code.reshape(shape3), np.float32(thr),
                          thin.reshape(shape3))
    del mag, code
    if mask is not None:
        thin &= mask
    if not thin.any():
        return thin
    structure = ndi.generate_binary_structure(arr.ndim, arr.ndim)
    grouped = ndi.binary_dilation(thin, structure, iterations=gap) if gap > 0 else thin
    groups, n = ndi.label(grouped, structure)
    del grouped
    length = np.bincount(groups[thin], minlength=n + 1)
    keep = length >= min_length
    keep[0] = False
    return keep[groups] & thin
