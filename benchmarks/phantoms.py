"""Synthetic segmentation phantoms with known labels, for ``segment_quality.py`` and the tests.

A phantom is a 3D (or 2D) "body" in air with organs of overlapping intensity, a bright bone-like
shell, and a few small bright lesions, degraded the way real scans are:

* partial volume — the scene is drawn at 2× resolution and block-averaged, so boundary voxels mix
  two tissues (the truth label is the majority tissue of the block);
* a smooth multiplicative bias field ``1 + b·(low-order polynomial)`` (MRI-like shading);
* additive Gaussian noise.

Classes (label value → tissue): 0 air/background, 1 soft tissue (body), 2 organ A, 3 organ B
(intensity between 1 and 2, overlapping both), 4 bone shell (bright), 5 lesions (small, the brightest,
inside organ A; about 0.1 % of the voxels).  The seed draws the organ and lesion positions and
sizes, the texture, the bias field and the noise; everything is deterministic for a given ``seed``.

>>> img, truth = make_phantom(24, setting="easy", seed=0)
>>> img.shape, truth.shape, int(truth.max())
((24, 24, 24), (24, 24, 24), 5)
"""

from __future__ import annotations

import numpy as np

#: class means in arbitrary "CT-like" units; 3 sits between 1 and 2 so distributions overlap.
CLASS_MEANS = {0: 0.0, 1: 100.0, 2: 170.0, 3: 135.0, 4: 240.0, 5: 320.0}
CLASS_NAMES = {0: "air", 1: "soft tissue", 2: "organ A", 3: "organ B", 4: "bone", 5: "lesion"}

#: difficulty settings: noise SD (units), bias amplitude (fraction), within-class texture SD.
SETTINGS = {
    "easy": dict(noise=10.0, bias=0.05, texture=4.0),
    "medium": dict(noise=18.0, bias=0.12, texture=6.0),
    "hard": dict(noise=26.0, bias=0.20, texture=8.0),
}


def _grid(n: int, ndim: int) -> list[np.ndarray]:
    ax = (np.arange(n, dtype=np.float32) + 0.5) / n * 2.0 - 1.0  # cell centres in [-1, 1]
    return list(np.meshgrid(*([ax] * ndim), indexing="ij"))


def _ellipsoid(coords, centre, radii) -> np.ndarray:
    r = sum(((c - c0) / r0) ** 2 for c, c0, r0 in zip(coords, centre, radii))
    return r <= 1.0


def _jitter(rng, centre, radii, shift=0.04, scale=0.1):
    """Centre moved by up to ``shift`` per axis, radii scaled by 1 ± ``scale`` (seeded)."""
    c = tuple(float(v) for v in np.asarray(centre) + rng.uniform(-shift, shift, len(centre)))
    r = tuple(float(v) for v in np.asarray(radii) * rng.uniform(1 - scale, 1 + scale, len(radii)))
    return c, r


def _scene(n: int, ndim: int, rng: np.random.Generator) -> np.ndarray:
    """Label scene at resolution n (per axis); the seed moves and resizes organs and lesions."""
    coords = _grid(n, ndim)
    lab = np.zeros((n,) * ndim, np.uint8)
    body_r = (0.85, 0.7, 0.8)[:ndim]
    outer = _ellipsoid(coords, (0.0,) * ndim, body_r)
    lab[outer] = 1
    # bone: a shell just inside the body surface, plus a "spine" rod
    inner = _ellipsoid(coords, (0.0,) * ndim, tuple(r - 0.07 for r in body_r))
    lab[outer & ~inner] = 4
    spine = _ellipsoid(coords, *_jitter(rng, (0.0, 0.45, 0.0)[:ndim], (0.1, 0.1, 0.9)[:ndim],
                                        shift=0.03))
    lab[spine] = 4
    a_c, a_r = _jitter(rng, (-0.3, -0.1, 0.1)[:ndim], (0.36, 0.32, 0.45)[:ndim])
    organ_a = _ellipsoid(coords, a_c, a_r)
    lab[organ_a] = 2
    organ_b = _ellipsoid(coords, *_jitter(rng, (0.35, -0.05, -0.1)[:ndim],
                                          (0.22, 0.28, 0.35)[:ndim]))
    lab[organ_b] = 3
    # second, spatially distant part of organ B (like a pair of kidneys)
    organ_b2 = _ellipsoid(coords, *_jitter(rng, (0.3, -0.35, 0.35)[:ndim],
                                           (0.12, 0.1, 0.15)[:ndim], shift=0.03))
    lab[organ_b2] = 3
    # lesions: three small spheres (radius 0.07-0.10) at random places well inside organ A
    for _ in range(3):
        c = np.asarray(a_c) + rng.uniform(-0.45, 0.45, ndim) * np.asarray(a_r)
        les = _ellipsoid(coords, tuple(c), (float(rng.uniform(0.07, 0.10)),) * ndim)
        lab[les & organ_a] = 5
    return lab


def _bias(n: int, ndim: int, amplitude: float, rng: np.random.Generator) -> np.ndarray:
    coords = _grid(n, ndim)
    poly = np.zeros((n,) * ndim, np.float32)
    for c in coords:
        a, b = rng.uniform(-1, 1, 2)
        poly += a * c + 0.5 * b * c * c
    poly /= max(float(np.abs(poly).max()), 1e-6)
    return (1.0 + amplitude * poly).astype(np.float32)


def make_phantom(n: int = 96, *, setting: str = "medium", ndim: int = 3,
                 seed: int = 0, supersample: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(image float32, truth uint8)`` of shape ``(n,)*ndim``.

    Parameters
    ----------
    n : int
        Size per axis (≥ 8).
    setting : {"easy", "medium", "hard"}
        Noise, bias-field amplitude and within-class texture (see ``SETTINGS``).
    ndim : {2, 3}
    seed : int
    supersample : int
        Partial-volume factor (the scene is drawn at ``supersample × n`` and block-averaged);
        1 = no partial volume (cheap: the speed benchmark uses it at 256³).
    """
    if setting not in SETTINGS:
        raise ValueError(f"unknown phantom setting {setting!r}; choose one of {sorted(SETTINGS)}")
    if ndim not in (2, 3) or n < 8:
        raise ValueError(f"phantom needs ndim 2 or 3 and n >= 8, got ndim={ndim}, n={n}")
    cfg = SETTINGS[setting]
    rng = np.random.default_rng(seed)
    f = int(supersample)
    fine = _scene(f * n, ndim, rng)
    means = np.array([CLASS_MEANS[i] for i in range(6)], np.float32)
    fine_img = means[fine]
    # within-class texture: smooth-ish random field, scaled per class
    tex = rng.normal(0.0, cfg["texture"], fine.shape).astype(np.float32)
    fine_img += np.where(fine > 0, tex, 0.0).astype(np.float32)
    if f == 1:
        img, truth = fine_img, fine
    else:
        # partial volume: f× block average; truth = the majority class of each block
        shape = (n, f) * ndim
        img = fine_img.reshape(shape).mean(axis=tuple(range(1, 2 * ndim, 2)))
        blocks = fine.reshape(shape).transpose(tuple(range(0, 2 * ndim, 2))
                                               + tuple(range(1, 2 * ndim, 2)))
        blocks = blocks.reshape((n,) * ndim + (-1,))
        counts = np.stack([(blocks == c).sum(-1) for c in range(6)], axis=-1)
        truth = counts.argmax(-1).astype(np.uint8)
    img = img * _bias(n, ndim, cfg["bias"], rng)
    img = img + rng.normal(0.0, cfg["noise"], img.shape).astype(np.float32)
    return img.astype(np.float32), truth
