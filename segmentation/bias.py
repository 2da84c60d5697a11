"""Smooth multiplicative bias-field (shading) estimation and correction.

MRI coil sensitivity and microscope illumination multiply the intensities by a slowly varying
field, so one tissue is brighter on one side of the image than on the other and a global
intensity clustering mixes classes whose ranges overlap there.  The classic remedy in
segmentation (Wells et al. 1996; Styner et al. 2000, PABIC) alternates clustering with a fit
of a smooth field to the ratio between each voxel and its cluster's centre.  Here the field is
a low-degree Legendre polynomial in the normalised voxel coordinates (degree ≤ 3 by default:
the total degree of the product terms), fitted by least squares to the SOM's random sample, so
the fit costs nothing at 256³ and only the correction touches every voxel.

Intensities are multiplied relative to a reference level (the scanner's zero): the pipeline
passes the lower clip value (feature −1: air in CT and MR, the backdrop of a photo), so
``corrected = ref + (x − ref) / field``.
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import legendre
from scipy import ndimage as ndi

from .errors import SegmentationError
from .kmeans import kmeans_rounds


def _exponents(ndim: int, degree: int) -> list[tuple[int, ...]]:
    """All exponent tuples of total degree ≤ ``degree`` (the constant term first)."""
    if ndim == 1:
        return [(i,) for i in range(degree + 1)]
    return [(i,) + rest for i in range(degree + 1) for rest in _exponents(ndim - 1, degree - i)]


def _axis_basis(u: np.ndarray, degree: int) -> np.ndarray:
    """Legendre polynomials P_0..P_degree at ``u`` (in [-1, 1]): shape (len(u), degree + 1)."""
    return legendre.legvander(np.asarray(u, np.float64), degree)


def unit_coords(index, size: int) -> np.ndarray:
    """Voxel indices along an axis of ``size`` voxels → voxel centres in [-1, 1]."""
    return (2.0 * (np.asarray(index, np.float64) + 0.5) / size) - 1.0


def _design(coords, degree: int) -> np.ndarray:
    """Design matrix (m, terms): every product term of ``_exponents`` at the sample points."""
    exps = _exponents(len(coords), degree)
    axes = [_axis_basis(c, degree) for c in coords]
    A = np.empty((axes[0].shape[0], len(exps)))
    for j, e in enumerate(exps):
        col = axes[0][:, e[0]].copy()
        for ax, p in zip(axes[1:], e[1:]):
            col *= ax[:, p]
        A[:, j] = col
    return A


def bias_at(coef, coords, *, degree: int = 3) -> np.ndarray:
    """The field at scattered points ``coords`` (ndim arrays in [-1, 1])."""
    return _design([np.asarray(c, np.float64) for c in coords], degree) @ np.asarray(coef)


def fit_bias_field(coords, ratio, *, degree: int = 3, weights=None) -> np.ndarray:
    """Least-squares Legendre coefficients of a smooth field through sampled ratios.

    Parameters
    ----------
    coords : sequence of ndim arrays (m,) — sample positions in [-1, 1] per axis.
    ratio : ndarray (m,) — (x − ref) / (centre − ref) per sample voxel.
    degree : int ≥ 1 — total degree of the polynomial.
    weights : ndarray (m,) or None.

    Ratios far from 1 (partial volume at a cluster boundary, a voxel assigned to the wrong
    cluster) would pull the fit; a second pass refits without the samples whose residual
    exceeds 3 robust SDs.  Returns the coefficients in the order of ``_exponents``.

    >>> rng = np.random.default_rng(0)
    >>> u, v = rng.uniform(-1, 1, (2, 4000))
    >>> c = fit_bias_field([u, v], 1.0 + 0.2 * u - 0.1 * u * v, degree=2)
    >>> (np.round(c, 3) + 0.0).tolist()
    [1.0, 0.0, 0.0, 0.2, -0.1, 0.0]
    """
    coords = [np.asarray(c, np.float64) for c in coords]
    ratio = np.asarray(ratio, np.float64)
    if degree < 1:
        raise SegmentationError(f"bias field degree {degree} must be >= 1")
    exps = _exponents(len(coords), degree)
    if ratio.size < 2 * len(exps):
        raise SegmentationError(f"bias field fit needs at least {2 * len(exps)} samples, got "
                                f"{ratio.size}")
    A = _design(coords, degree)
    w = np.ones_like(ratio) if weights is None else np.asarray(weights, np.float64)
    keep = w > 0
    coef = np.zeros(len(exps))
    for _ in range(2):
        sw = np.sqrt(w[keep])
        coef = np.linalg.lstsq(A[keep] * sw[:, None], ratio[keep] * sw, rcond=None)[0]
        resid = ratio - A @ coef
        sd = 1.4826 * float(np.median(np.abs(resid[keep]))) + 1e-12
        keep = (w > 0) & (np.abs(resid) <= 3.0 * sd)
        if np.count_nonzero(keep) < 2 * len(exps):
            break
    return coef


def eval_bias_field(coef, shape, *, degree: int = 3, slab=None, box=None) -> np.ndarray:
    """The field on the voxel grid ``shape`` (or on rows ``slab`` of the first axis, or on the
    sub-box ``box``, one slice per axis: a block of the chunked engine), float32."""
    exps = _exponents(len(shape), degree)
    axes = [_axis_basis(unit_coords(np.arange(s), s), degree) for s in shape]
    if slab is not None:
        axes[0] = axes[0][slab]
    if box is not None:
        axes = [a[s] for a, s in zip(axes, box)]
    out_shape = tuple(a.shape[0] for a in axes)
    field = np.zeros(out_shape, np.float64)
    # group the terms by their first-axis exponent: one full-size add per first-axis degree
    for p0 in range(degree + 1):
        rest = np.zeros(out_shape[1:], np.float64)
        for c, e in zip(coef, exps):
            if e[0] != p0:
                continue
            term = np.array(c)
            for ax, p in zip(axes[1:], e[1:]):
                term = np.multiply.outer(term, ax[:, p])
            rest += term
        field += np.multiply.outer(axes[0][:, p0], rest)
    return field.astype(np.float32)


def correct_bias(features, coef, *, degree: int, reference: float, n_colour: int,
                 bounds=(0.2, 5.0), log_field: bool = False,
                 chunk: int = 16) -> tuple[float, float]:
    """Divide the colour features (n, d) of an image of spatial ``shape`` by the field, in place.

    ``features`` is ``(spatial..., d)``; only the first ``n_colour`` columns are corrected
    (relative to ``reference``); the first axis is processed ``chunk`` rows at a time so no
    full-size field is ever held.  The field is clamped to ``bounds``: the pipeline passes the
    range the fit takes on the voxels it was fitted to, so a polynomial that swings in an
    empty corner (air, outside the body) cannot blow intensities up there.  Returns the
    field's (min, max) after clamping.  ``log_field``: the coefficients are of the log of the
    field (:func:`fit_log_field_sharpen`).
    """
    shape = features.shape[:-1]
    lo, hi = np.inf, -np.inf
    ref = np.float32(reference)
    for start in range(0, shape[0], chunk):
        sl = slice(start, min(start + chunk, shape[0]))
        f = eval_bias_field(coef, shape, degree=degree, slab=sl)
        if log_field:
            f = np.exp(f)
        f = np.clip(f, np.float32(bounds[0]), np.float32(bounds[1]))
        lo, hi = min(lo, float(f.min())), max(hi, float(f.max()))
        block = features[sl][..., :n_colour]
        block -= ref
        block /= f[..., None]
        block += ref
    return lo, hi


def _gauss_kernel(sigma_bins: float) -> np.ndarray:
    half = max(int(np.ceil(4 * sigma_bins)), 1)
    t = np.arange(-half, half + 1, dtype=np.float64)
    g = np.exp(-0.5 * (t / sigma_bins) ** 2)
    return g / g.sum()


def sharpen_expectation(u, *, bins: int = 200, fwhm: float = 0.15,
                        wiener_noise: float = 0.01) -> np.ndarray:
    """N3's step (Sled et al. 1998): for each log intensity, its expected value under the
    sharpened histogram.

    The histogram of the log intensities ``u`` is taken as a sharp one blurred by a Gaussian of
    ``fwhm`` (log units: 0.15 ≈ a 15 % multiplicative spread); a Wiener filter deconvolves it,
    and ``E[v | u]`` under the sharp histogram is returned per sample.  ``u − E[v | u]`` is what
    the shading added to that sample's log intensity, to be smoothed by the field fit.
    """
    u = np.asarray(u, np.float64)
    lo, hi = np.percentile(u, [0.1, 99.9])
    if not hi > lo:
        return u.copy()
    width = (hi - lo) / (bins - 1)
    hist = np.bincount(np.clip(np.rint((u - lo) / width), 0, bins - 1).astype(np.int64),
                       minlength=bins).astype(np.float64)
    centres = lo + width * np.arange(bins)
    sigma = fwhm / 2.3548 / width  # in bins
    pad = 1 << int(np.ceil(np.log2(bins * 2 + 8 * sigma + 1)))
    g = _gauss_kernel(sigma)
    half = len(g) // 2
    kernel = np.zeros(pad)
    kernel[:half + 1] = g[half:]
    kernel[-half:] = g[:half]
    kf = np.fft.rfft(kernel)
    hf = np.fft.rfft(hist, pad)
    sharp = np.fft.irfft(hf * np.conj(kf) / (np.abs(kf) ** 2 + wiener_noise), pad)[:bins]
    sharp = np.maximum(sharp, 0.0)
    num = ndi.convolve1d(sharp * centres, g, mode="constant")
    den = ndi.convolve1d(sharp, g, mode="constant")
    expect = np.where(den > 1e-12 * den.max(), num / np.maximum(den, 1e-300), centres)
    return np.interp(u, centres, expect)


def fit_log_field_sharpen(coords, values, *, degree: int = 2, iterations: int = 40,
                          fwhm: float = 0.15, tol: float = 1e-3) -> np.ndarray:
    """Label-free shading estimate (N3 with a polynomial field): Legendre coefficients of the
    log field such that ``values / exp(field)`` has the sharpest histogram.

    ``values`` are positive intensities above the reference (foreground samples only).  Each
    iteration deconvolves the histogram of the corrected log intensities
    (:func:`sharpen_expectation`), fits the polynomial to what the deconvolution says each
    sample is off by, and adds it to the field, until the field changes by less than ``tol``
    (RMS, log units).  The field's mean over the samples is kept at 0 (the overall brightness
    is not the field's business).  Unlike a fit to the ratio between voxels and their cluster
    centres, this needs no labels, so a tissue that the shading pushed into its neighbour's
    cluster does not leak into the field.

    >>> rng = np.random.default_rng(0)
    >>> u = rng.uniform(-1, 1, 20000)
    >>> tissue = np.where(rng.random(20000) < 0.5, 1.0, 1.6) * rng.normal(1, 0.03, 20000)
    >>> c = fit_log_field_sharpen([u], tissue * np.exp(0.25 * u), degree=1)
    >>> round(float(c[1]), 2)
    0.25
    """
    coords = [np.asarray(c, np.float64) for c in coords]
    v = np.asarray(values, np.float64)
    if np.any(v <= 0):
        raise SegmentationError("fit_log_field_sharpen needs positive intensities")
    A = _design(coords, degree)
    if v.size < 2 * A.shape[1]:
        raise SegmentationError(f"bias field fit needs at least {2 * A.shape[1]} samples, got "
                                f"{v.size}")
    u = np.log(v)
    coef = np.zeros(A.shape[1])
    solve = np.linalg.pinv(A)  # the design is the same every iteration: one SVD
    for _ in range(iterations):
        field = A @ coef
        y = u - field
        resid = y - sharpen_expectation(y, fwhm=fwhm)
        step = solve @ resid
        coef += step
        coef[0] -= float(np.mean(A @ coef))  # the basis's constant term carries the mean
        if np.sqrt(np.mean((A @ step) ** 2)) < tol:
            break
    return coef


def fit_shading(data, centres, coords, *, degree: int, method: str, n_colour: int, tail: bool):
    """Bias-field coefficients from the SOM sample, the range the field takes on the voxels
    fitted (it bounds the field everywhere), and the field at every sample.

    ``data`` (m, d) are the sample's features (unclipped), ``coords`` its positions per axis in
    [-1, 1], ``centres`` the map's centres (the background first, the bright-tail one last if
    ``tail``).

    The sample is clustered with a few k-means rounds from ``centres``; the background cluster
    (air: its intensity is noise over ~0) takes no part.  Brightness is relative to feature −1,
    the darkest clip level.  ``"sharpen"`` fits the log field that sharpens the histogram of
    the rest (no labels needed); ``"clusters"`` fits the field through each voxel's ratio to its
    cluster's centre (not the bright-tail cluster: a few voxels with an anchored centre), on
    the original features, so every fit is of the whole field.
    """
    clipped = np.clip(data, -1.0, 1.0)
    lab, cen, _, _ = kmeans_rounds(clipped, centres, rounds=3)
    b = data[:, :n_colour].mean(1, dtype=np.float64) + 1.0
    cb = cen[:, :n_colour].mean(1) + 1.0
    w = (lab != 0) & (cb[lab] > 0.05) & (b > 1e-3)
    if method == "sharpen":
        coef = fit_log_field_sharpen([c[w] for c in coords], b[w], degree=degree)
        on_fitted = np.exp(bias_at(coef, [c[w] for c in coords], degree=degree))
        field_s = np.exp(bias_at(coef, coords, degree=degree))
    else:
        if tail:
            w &= lab != len(cen) - 1
        ratio = np.where(w, b / np.maximum(cb[lab], 1e-6), 1.0)
        coef = fit_bias_field(coords, ratio, degree=degree, weights=w.astype(np.float64))
        on_fitted = bias_at(coef, [c[w] for c in coords], degree=degree)
        field_s = bias_at(coef, coords, degree=degree)
    bounds = (max(float(on_fitted.min()), 0.2), min(float(on_fitted.max()), 5.0))
    return coef, bounds, np.clip(field_s, *bounds)
