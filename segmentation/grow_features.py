"""Features and per-object intensity bands for the seeded grow.

Two filter responses at one scale — Gaussian-smoothed intensity and local standard deviation
(the texture cue that separates touching objects of equal mean) — are quantised to ``N_BINS``
bins each.  Every seeded object gets, per feature, the band ``median ± width · spread`` of its
seed voxels (spread = 1.4826 · MAD, floored at half the image's noise step); the grow front
(:mod:`.grow_kernels`) does not let an object claim a voxel outside its bands.  The background
value has no band.  Encoded as tables ``(K, F, B)`` of 0 (inside) / −inf (outside) so the kernel
looks them up like any per-label cost.

Default widths (docs/grow.md has the sweep): texture 8; intensity off, because a few seed
voxels at an object's brightest point (a nucleus centre, one side of a bias field) give a band
that cuts the object's own rim (3D nuclei Dice 0.81 → 0.65 with it on).  Smoothed naive-Bayes
histograms as a soft per-voxel cost were measured too and lost to the plain flood on the CT.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi

from . import grow_kernels as gk
from ._gauss1d import gauss_axis

N_BINS = 256
FEATURES = ("smooth", "local_std")
TEXTURE_BAND = 8.0      # local-std band half-width, robust standard deviations of the seeds
INTENSITY_BAND = None   # smoothed-intensity band: off by default (see above)
_FLOOR = 0.5      # spread floor, in units of the image's noise step


def as_grid(a):
    """``a`` on the grow's 3D grid: a 2D image or seed array as one slice (a view)."""
    return a[None] if a.ndim == 2 else a


def sigmas(spacing, scale):
    """Gaussian σ per axis: ``scale`` voxels of the finest axis, in physical units."""
    spacing = np.asarray(spacing, float)
    return tuple(scale * spacing.min() / spacing)


_SLAB = 32      # slices per slab of the filters: a cancel check between slabs
_SLAB_VOXELS = 1 << 22   # a volume of at most this many voxels is filtered in one slab
_TRUNCATE = 4.0  # scipy's default Gaussian truncation, in σ


def slab_slices(shape) -> int:
    """Slices per slab of :func:`slabwise` for a volume of ``shape``: all of them (one slab)
    when it holds at most :data:`_SLAB_VOXELS` voxels, else :data:`_SLAB`.  A slab recomputes
    a halo of the kernel's reach on both sides (3-5 slices at the grow's σ) and its filters run
    once more from Python: a first grow's features took 1.15× the time of one pass over the
    whole volume on the four cases of 91-127 slices measured (docs/grow.md, "Fixed costs,
    fourth pass"), and a pass over 4 M voxels (~0.1-0.3 s of filters on this machine) keeps
    a cancel prompt.  Bigger volumes keep slabs of 32 slices: at 256³ slabs of 64 or one slab
    were not faster (their bigger temporaries; same section)."""
    if int(np.prod(shape, dtype=np.int64)) <= _SLAB_VOXELS:
        return max(int(shape[0]), 1)
    return _SLAB


def slabwise(fn, image, sigma0, *, check=None, out_dtype=np.float32, n_out=None):
    """``fn(image)`` computed in slabs along axis 0, with a halo of the Gaussian's reach.

    Slabs of :func:`slab_slices` slices.  Exact for separable Gaussian filters with scipy's
    truncation (the halo covers the kernel radius), and ``check`` (a callable that may raise,
    e.g. on cancel) runs between slabs, so a long filter on a big volume never blocks a cancel
    for more than one slab.  With
    ``n_out``, ``fn`` returns that many arrays and so does this (a tuple).
    """
    n = image.shape[0]
    one = n_out is None
    slab = slab_slices(image.shape)
    if n <= 2 * slab or check is None:
        res = (fn(image),) if one else fn(image)
        res = tuple(r.astype(out_dtype, copy=False) for r in res)
        return res[0] if one else res
    halo = int(_TRUNCATE * sigma0 + 0.5) + 1
    outs = tuple(np.empty(image.shape, out_dtype) for _ in range(1 if one else n_out))
    for lo in range(0, n, slab):
        hi = min(lo + slab, n)
        a, b = max(lo - halo, 0), min(hi + halo, n)
        res = fn(image[a:b])
        for out, r in zip(outs, (res,) if one else res):
            out[lo:hi] = r[lo - a:hi - a]
        check()
    return outs[0] if one else outs


def smooth_and_gradient(image, sig):
    """``(gaussian_filter(image, sig), gaussian_gradient_magnitude(image, sig))`` of a 3D
    float32 image, bit for bit as scipy gives them, in 9 one-axis passes instead of 12: the
    passes the four separable filters share (axis 0 smoothed, then axis 1) are run once."""
    def g(a, axis, order=0):   # = ndi.gaussian_filter1d(a, sig[axis], axis, order, float32)
        return gauss_axis(a, sig[axis], axis, order, _TRUNCATE)
    if min(sig) <= 1e-15:  # scipy skips such an axis: leave it to scipy
        return ndi.gaussian_filter(image, sig), ndi.gaussian_gradient_magnitude(image, sig)
    s0 = g(image, 0)
    s01 = g(s0, 1)
    relief = g(g(g(image, 0, 1), 1), 2)      # d/d axis 0, smoothed along 1 and 2
    np.multiply(relief, relief, relief)
    tmp = g(g(s0, 1, 1), 2)                  # d/d axis 1
    del s0
    np.multiply(tmp, tmp, tmp)
    relief += tmp
    tmp = g(s01, 2, 1)                       # d/d axis 2
    np.multiply(tmp, tmp, tmp)
    relief += tmp
    np.sqrt(relief, relief)
    return g(s01, 2), relief


def gaussian(image, sig):
    """``ndi.gaussian_filter(image, sig)`` of a 3D float32 image, bit for bit (scipy's passes
    along axes 0, 1, 2 in order, each rounded to float32), by :func:`._gauss1d.gauss_axis`."""
    if min(sig) <= 1e-15:  # scipy skips such an axis: leave it to scipy
        return ndi.gaussian_filter(image, sig)
    out = image
    for axis in range(3):
        out = gauss_axis(out, sig[axis], axis, 0, _TRUNCATE)
    return out


def feature_stack(image, *, spacing, scale=1.0, check=None):
    """Float32 ``[smoothed intensity, local std]`` of a 3D ``image`` at σ = ``scale`` voxels.

    ``check`` (a callable, may raise) runs between slabs so a caller can cancel.
    """
    img = np.asarray(image, np.float32)
    sig = sigmas(spacing, scale)
    smooth = slabwise(lambda a: gaussian(a, sig), img, sig[0], check=check)
    sq = slabwise(lambda a: gaussian(a * a, sig), img, sig[0], check=check)
    np.subtract(sq, smooth * smooth, out=sq)
    np.maximum(sq, 0.0, out=sq)
    return [smooth, np.sqrt(sq, out=sq)]


def valley_depth(image, *, spacing, scale=1.0, check=None):
    """Float32 ``max(λ₁, 0) · σ²``: how much a voxel lies in a dark valley (intensity units).

    λ₁ is the largest eigenvalue of the Hessian at Gaussian σ = ``scale`` voxels of the finest
    axis (second derivatives in physical units, so anisotropic voxels see the same curvature).
    It is large in the dim saddles where bright blobs touch — which no gradient marks, since
    the intensity is flat there — and ≈ 0 on edges and inside objects.  Slab-wise like
    :func:`slabwise`; ``check`` runs between slabs.
    """
    img = np.asarray(image, np.float32)
    sig = sigmas(spacing, scale)
    step = np.asarray(spacing, float)
    sigma_phys = scale * float(step.min())
    pairs = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]

    def depth(a):
        h = np.empty(a.shape + (3, 3), np.float32)
        for i, j in pairs:
            order = [0, 0, 0]
            order[i] += 1
            order[j] += 1
            d = ndi.gaussian_filter(a, sig, order=order) / (step[i] * step[j])
            h[..., i, j] = d
            h[..., j, i] = d
        top = np.linalg.eigvalsh(h)[..., -1]
        return np.maximum(top, 0.0) * sigma_phys ** 2

    return slabwise(depth, img, sig[0], check=check)


def quantise(features, valid=None, *, n_bins=N_BINS):
    """(bins ``(F, N)`` uint8, bin centres ``(F, B)``): each feature's 0.5–99.5 % range in bins.

    ``bins`` is a view of voxel-major storage (``bins.T`` is C-contiguous ``(N, F)``).

    The range is taken over ``valid`` (flat bool, optional); values beyond it go to the end bins.
    """
    # (F, N) view of voxel-major (N, F) storage: the grow front reads a voxel's bins together
    bins = np.empty((features[0].size, len(features)), np.uint8).T
    centres = np.empty((len(features), n_bins))
    for f, feat in enumerate(features):
        flat = feat.ravel()
        sample = flat if valid is None else flat[valid]
        if sample.size > 2_000_000:  # percentiles from a strided sample: same range, less time
            sample = sample[:: sample.size // 1_000_000]
        lo, hi = range_percentiles(sample) if sample.size else (0.0, 1.0)
        width = (float(hi - lo) if hi > lo else 1.0) / n_bins
        # = np.clip((flat - lo) / width, 0, n_bins - 1).astype(np.uint8), in the dtype numpy
        # computes that expression in, without its three temporaries
        kind = np.result_type(np.result_type(flat, lo), width).type
        column = np.empty(flat.size, np.uint8)
        gk.bin_index(flat, kind(lo), kind(width), n_bins, column)
        bins[f] = column
        centres[f] = lo + (np.arange(n_bins) + 0.5) * width
    return bins, centres


def range_percentiles(sample):
    """``np.percentile(sample, [0.5, 99.5])``, bit for bit, without partitioning all of a big
    sample: only the ``k`` lowest and ``k`` highest values are found (among the values beyond
    two thresholds read off a strided subsample, then checked), and ``np.percentile`` runs on
    a sorted stand-in of the sample's length that holds exactly those values at the ranks it
    reads (``(n - 1) · q`` and the next; ``k`` leaves 3 ranks of margin), so its own
    interpolation gives the result.  Falls back to ``np.percentile`` itself when a threshold
    falls short."""
    sample = np.ravel(sample)
    n = sample.size
    k = int(0.005 * n) + 4
    if n < 8192 or not np.issubdtype(sample.dtype, np.floating):
        return np.percentile(sample, [0.5, 99.5])
    sub = np.sort(sample[:: n // 2048])
    j = min(int(2.0 * k * sub.size / n) + 4, sub.size - 1)
    low = sample[sample <= sub[j]]
    high = sample[sample >= sub[sub.size - 1 - j]]
    if low.size < k or high.size < k or 2 * k > n:
        return np.percentile(sample, [0.5, 99.5])
    stand_in = np.empty(n, sample.dtype)
    stand_in[:k] = np.sort(np.partition(low, k - 1)[:k])
    stand_in[n - k:] = np.sort(np.partition(high, high.size - k)[high.size - k:])
    # the middle (ranks it never reads) a rising ramp between them, not one repeated value:
    # the stand-in stays sorted, and numpy's selection runs 0.18 instead of 0.31 ms on it
    stand_in[k:n - k] = np.linspace(float(stand_in[k - 1]), float(stand_in[n - k]), n - 2 * k)
    return np.percentile(stand_in, [0.5, 99.5], overwrite_input=True)


def band_tables(features_at_seeds, seed_label, n_labels, centres, noise, *, widths, free=()):
    """Tables ``(K, F, B)`` float32: 0 where bin ``b`` of feature ``f`` is in label ``k``'s band.

    ``features_at_seeds`` is ``(F, S)`` (the seeds' feature values), ``seed_label`` their label
    indices, ``widths`` one half-width per feature (None: no band); labels in ``free`` (the
    background) get no band.
    """
    n_feat, n_bins = centres.shape
    tables = np.zeros((n_labels, n_feat, n_bins), np.float32)
    for lab in range(n_labels):
        if lab in free:
            continue
        sel = seed_label == lab
        for f in range(n_feat):
            width = widths[f]
            if width is None:
                continue
            vals = features_at_seeds[f, sel]
            med = float(np.median(vals))
            spread = max(1.4826 * float(np.median(np.abs(vals - med))), _FLOOR * noise)
            outside = np.abs(centres[f] - med) > width * spread
            tables[lab, f, outside] = -np.inf
    return tables
