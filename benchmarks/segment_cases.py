"""Cases for the real-scan table of ``benchmarks/segment_quality.py``: real scans, their
synthetic degradations, and phantoms from two differently built generators.

Real scans come from :mod:`benchmarks.real_scans` (the shared TotalSegmentator CT and MR, the
pyradiomics lung-tumour CT and brain-lesion MR, stardist's 3D nuclei, nilearn's MNI T1 with grey
and white matter; provenance there).  Degradations (:func:`degrade`) rescale an MR to 0–255 and
multiply it by a smooth bias field of one of three shapes, then add Gaussian noise:

* ``"random"`` — Gaussian-filtered white noise (σ = a quarter of the field of view), a smooth
  field with no fixed form;
* ``"poly"`` — a random quadratic polynomial of the unit coordinates;
* ``"coil"`` — a surface-coil falloff exp(−distance from one face / (0.6 · extent)).

Each field is scaled to ``1 ± strength`` over the volume.  A CT gets only noise (HU are
calibrated: there is no multiplicative shading to simulate).

Phantom generators: :func:`benchmarks.phantoms.make_phantom` (a body with organs, shell bone
and lesions, drawn at 2× and block-averaged) and :func:`blob_phantom` here — built
differently: the tissue layout is the arg-max of K smoothed random fields (irregular, touching
regions of every size), class means drawn at random with a minimum gap, per-class texture, a
random smooth bias field and a Gaussian point-spread blur before the noise.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi


def _unit_grid(shape):
    return np.meshgrid(*[np.linspace(-1.0, 1.0, s) for s in shape], indexing="ij")


def bias_field(shape, shape_kind: str, strength: float, seed: int) -> np.ndarray:
    """A smooth multiplicative field of ``shape`` ranging over ``1 ± strength``."""
    rng = np.random.default_rng(seed)
    if shape_kind == "random":
        sigma = [max(s / 4.0, 1.0) for s in shape]
        g = ndi.gaussian_filter(rng.normal(size=shape), sigma, mode="wrap")
    elif shape_kind == "poly":
        xs = _unit_grid(shape)
        g = sum(rng.normal() * x for x in xs)
        for i in range(len(xs)):
            for j in range(i, len(xs)):
                g = g + 0.7 * rng.normal() * xs[i] * xs[j]
    elif shape_kind == "coil":
        ax = int(rng.integers(0, len(shape) - 1))  # an in-plane face
        xs = _unit_grid(shape)
        d = (xs[ax] + 1.0) / 2.0 if rng.random() < 0.5 else (1.0 - xs[ax]) / 2.0
        g = np.exp(-d / 0.6)
    else:
        raise ValueError(f"unknown bias shape {shape_kind!r}")
    g = (g - g.min()) / max(float(g.max() - g.min()), 1e-12)  # 0..1
    return (1.0 - strength + 2.0 * strength * g).astype(np.float32)


def degrade(image, *, kind: str, bias: str | None = None, strength: float = 0.0,
            noise: float = 0.0, seed: int = 0) -> np.ndarray:
    """``image`` degraded: for ``kind="mr"`` rescaled to 0–255 (0 → 0, its 99.9th percentile →
    255), times :func:`bias_field`, plus noise of SD ``noise`` (on 0–255); for ``kind="ct"`` HU
    plus noise of SD ``noise`` HU."""
    rng = np.random.default_rng(seed + 1000)
    img = np.asarray(image, np.float32)
    if kind == "mr":
        top = float(np.percentile(img, 99.9))
        img = np.clip(img, 0, None) * np.float32(255.0 / max(top, 1e-6))
        if bias:
            img = img * bias_field(img.shape, bias, strength, seed)
    return (img + rng.normal(0.0, noise, img.shape).astype(np.float32)) if noise else img


def blob_phantom(n: int = 64, *, classes: int = 5, noise: float = 12.0, bias: float = 0.15,
                 seed: int = 1):
    """``(image, truth)``: ``classes`` tissues laid out as the arg-max of smoothed random fields
    (n³), means at random ≥ 25 apart in 20..230, texture SD 4, a random smooth field of
    ``±bias``, a Gaussian blur σ 0.8 voxel (partial volume), noise SD ``noise``; truth 0..classes−1."""
    rng = np.random.default_rng(seed)
    shape = (n, n, n)
    scales = rng.uniform(n / 16, n / 7, classes)
    fields = np.stack([ndi.gaussian_filter(rng.normal(size=shape), s) / s ** -1.5
                       for s in scales])
    fields[0] += 0.5 * fields[0].std()  # the first tissue (background-like) is the largest
    truth = np.argmax(fields, axis=0).astype(np.int32)
    while True:
        means = np.sort(rng.uniform(20, 230, classes))
        if np.min(np.diff(means)) >= 25:
            break
    rng.shuffle(means)
    tex = ndi.gaussian_filter(rng.normal(size=shape), 1.0)
    img = means[truth] + 4.0 * tex / tex.std()
    img = ndi.gaussian_filter(img.astype(np.float32), 0.8)
    img = img * bias_field(shape, "random", bias, seed + 7)
    img = img + rng.normal(0, noise, shape)
    return img.astype(np.float32), truth
