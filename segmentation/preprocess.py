"""Phase 1.1 (optional pre-processing) and the feature scaling to [-1, 1] the later phases use.

Every function returns a new float32 array and works on 2D, 3D and channel-last colour images.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi

from . import _kernels
from ._median27 import median27
from .errors import SegmentationError


def _check_image(image, name: str) -> np.ndarray:
    arr = np.asarray(image)
    if arr.ndim not in (2, 3, 4) or arr.size == 0:
        raise SegmentationError(f"{name}: expected a non-empty 2D/3D array (optionally with a "
                                f"trailing channel axis), got shape {arr.shape}")
    if arr.dtype.kind not in "biuf":
        raise SegmentationError(f"{name}: expected a numeric array, got dtype {arr.dtype}")
    return arr


def _per_channel(fn, image: np.ndarray, channel_axis: int | None) -> np.ndarray:
    if channel_axis is None:
        return fn(image).astype(np.float32, copy=False)
    arr = np.moveaxis(image, channel_axis, -1)
    out = np.stack([fn(arr[..., c]) for c in range(arr.shape[-1])], axis=-1)
    return np.moveaxis(out.astype(np.float32, copy=False), -1, channel_axis)


def equalize(image, *, method: str = "global", clip: float = 0.01, mask=None,
             channel_axis: int | None = None) -> np.ndarray:
    """Histogram equalisation (``"global"``) or CLAHE (``"adaptive"``); result in [0, 1].

    >>> out = equalize(np.array([[0, 1], [2, 100]], float))
    >>> bool(out.min() >= 0 and out.max() <= 1)
    True
    """
    from skimage import exposure

    arr = _check_image(image, "equalize")
    if method not in ("global", "adaptive"):
        raise SegmentationError(f"equalize: method must be 'global' or 'adaptive', got {method!r}")

    def one(a):
        a = a.astype(np.float32)
        if method == "global":
            return exposure.equalize_hist(a, nbins=256, mask=mask)
        lo, hi = float(a.min()), float(a.max())
        scaled = (a - lo) / (hi - lo) if hi > lo else np.zeros_like(a)
        return exposure.equalize_adapthist(scaled, clip_limit=clip)

    return _per_channel(one, arr, channel_axis)


_median27_locked = _kernels._serialised(median27)


def _median3(a):
    """3×3 (2D) or 3×3×3 (3D) median, edge-clamped (the selection network of ``_median27``)."""
    a = np.ascontiguousarray(a, np.float32)
    shape3 = (1,) * (3 - a.ndim) + a.shape
    out = np.empty(shape3, np.float32)
    _median27_locked(a.reshape(shape3), out)
    return out.reshape(a.shape)


def lowpass(image, *, method: str = "gaussian", sigma: float = 1.0, size: int = 3,
            channel_axis: int | None = None) -> np.ndarray:
    """Noise removal: Gaussian (``sigma`` voxels) or median (``size``³ window) filter.

    >>> bool(lowpass(np.eye(5), sigma=1.0).max() < 1.0)
    True
    """
    arr = _check_image(image, "lowpass")
    if method == "gaussian":
        fn = lambda a: ndi.gaussian_filter(a.astype(np.float32), sigma, mode="nearest")  # noqa: E731
    elif method == "median" and size == 3:
        fn = _median3  # numba kernel, same result as ndi.median_filter(size=3, mode="nearest")
    elif method == "median":
        fn = lambda a: ndi.median_filter(a.astype(np.float32), size=size, mode="nearest")  # noqa: E731
    else:
        raise SegmentationError(f"lowpass: method must be 'gaussian' or 'median', got {method!r}")
    return _per_channel(fn, arr, channel_axis)


def highpass(image, *, amount: float = 1.0, sigma: float = 2.0,
             channel_axis: int | None = None) -> np.ndarray:
    """High-pass emphasis by unsharp masking: ``x + amount · (x − gauss(x, sigma))``.

    >>> out = highpass(np.array([[0., 0, 0], [0, 1, 0], [0, 0, 0]]), amount=1.0, sigma=1.0)
    >>> bool(out[1, 1] > 1.0)
    True
    """
    arr = _check_image(image, "highpass")

    def one(a):
        a = a.astype(np.float32)
        return a + amount * (a - ndi.gaussian_filter(a, sigma, mode="nearest"))

    return _per_channel(one, arr, channel_axis)


def unit_range(image, *, percentiles=(0.0, 100.0), mask=None, seed: int = 0,
               sample: int = 200_000, clip: bool = True) -> tuple[np.ndarray, float, float]:
    """Scale to [-1, 1] between two percentiles (clipping outside); returns (scaled, lo, hi).

    ``clip=False`` leaves values beyond the percentiles outside [-1, 1] (the pipeline clips
    after its bias-field correction, so the correction sees the unclipped intensities).

    All channels share one range, as in the paper's Fig. 8 (min and max over R, G and B).  The
    percentiles are estimated on a random sample of at most ``sample`` values (exact for small
    images).

    >>> out, lo, hi = unit_range(np.array([0., 5., 10.]))
    >>> out.tolist(), lo, hi
    ([-1.0, 0.0, 1.0], 0.0, 10.0)
    """
    arr = np.asarray(image)
    flat = arr.reshape(-1) if mask is None else arr[mask].reshape(-1)
    if flat.size > sample:
        rng = np.random.default_rng(seed)
        flat = flat[rng.integers(0, flat.size, sample)]
    plo, phi = percentiles
    lo = float(np.percentile(flat, plo)) if plo > 0 else float(flat.min())
    hi = float(np.percentile(flat, phi)) if phi < 100 else float(flat.max())
    if not hi > lo:  # percentiles collapsed (mostly-constant image): fall back to min/max
        lo, hi = float(np.min(arr)), float(np.max(arr))
    if not hi > lo:
        raise SegmentationError(f"image is constant (every value is {lo:g}); segmentation needs "
                                "at least two distinct values")
    scale = np.float32(2.0 / (hi - lo))
    out = arr.astype(np.float32)  # a copy: the caller's array is never modified
    out -= np.float32(lo)
    out *= scale
    out -= np.float32(1.0)
    if clip:
        np.clip(out, -1.0, 1.0, out=out)
    return out, lo, hi
