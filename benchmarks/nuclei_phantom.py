"""A synthetic nuclei generator for the real-scan table's tuning set: touching and near-touching
ellipsoids at fine relative spacing (objects a few voxels across, a few voxels apart).

Built to give the epsilon split's rule an object-level tuning case at fine spacing — the kind the
held-out stardist nuclei are, but drawn here from scratch (no stardist data, no shape model of
it): each nucleus is an ellipsoid with random semi-axes and orientation; most are placed next to
an already placed one at a gap of ``gap`` voxels (clusters of neighbours), the rest anywhere;
nuclei never overlap and keep at least one background voxel between them (so the truth's
instances are separate 26-connected parts).  The image: a dim background, each nucleus its own
brightness, chromatin-like texture (smoothed noise) inside, an anisotropic Gaussian blur (the
microscope's point-spread function, longer along the first axis), a smooth random intensity
field, and noise whose SD grows with the signal (shot-noise-like).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi
from scipy.spatial.transform import Rotation

from benchmarks.segment_cases import bias_field


def _ellipsoid(centre, semi, rot, shape):
    """Box (slices) and boolean mask of an ellipsoid with ``semi`` axes rotated by ``rot``."""
    r = int(np.ceil(max(semi))) + 1
    lo = [max(0, int(np.floor(c)) - r) for c in centre]
    hi = [min(s, int(np.ceil(c)) + r + 1) for c, s in zip(centre, shape)]
    if any(h - lo_ < 2 for lo_, h in zip(lo, hi)):
        return None, None
    grid = np.stack(np.meshgrid(*[np.arange(a, b) for a, b in zip(lo, hi)], indexing="ij"), -1)
    local = (grid - np.asarray(centre)) @ rot  # into the ellipsoid's frame
    mask = np.sum((local / np.asarray(semi)) ** 2, -1) <= 1.0
    return tuple(slice(a, b) for a, b in zip(lo, hi)), mask


def nuclei_phantom(shape=(40, 64, 64), *, n_nuclei: int = 60, radius=(3.0, 6.0),
                   gap=(1.0, 4.0), cluster_share: float = 0.75, noise: float = 8.0,
                   bias: float = 0.15, blur=(1.6, 1.0, 1.0), seed: int = 1):
    """``(image, truth)``: ``truth`` 0 = background, 1..n = nucleus instances.

    ``radius``: range of the semi-axes (voxels); ``gap``: range of the surface gap (voxels,
    along the line of centres) at which a nucleus is placed beside a neighbour, for a share
    ``cluster_share`` of the nuclei; ``noise``: noise SD at the background level (it grows
    with the square root of the signal); ``bias``: the random smooth field's ±strength;
    ``blur``: the point-spread SD per axis (voxels)."""
    rng = np.random.default_rng(seed)
    truth = np.zeros(shape, np.int32)
    grown = np.zeros(shape, bool)  # nuclei dilated by one voxel (26): none may overlap
    placed = []  # (centre, mean semi-axis)
    full = ndi.generate_binary_structure(3, 3)
    tries = 0
    while len(placed) < n_nuclei and tries < 40 * n_nuclei:
        tries += 1
        semi = rng.uniform(*radius, 3)
        rot = Rotation.random(random_state=int(rng.integers(1 << 31))).as_matrix()
        if placed and rng.random() < cluster_share:
            c0, r0 = placed[int(rng.integers(len(placed)))]
            d = rng.normal(size=3)
            d /= np.linalg.norm(d)
            centre = np.asarray(c0) + d * (r0 + semi.mean() + rng.uniform(*gap))
        else:
            centre = rng.uniform(0, 1, 3) * (np.asarray(shape) - 1)
        if np.any(centre < semi.min()) or np.any(centre > np.asarray(shape) - 1 - semi.min()):
            continue
        box, mask = _ellipsoid(centre, semi, rot, shape)
        if box is None or mask.sum() < 20 or (grown[box] & mask).any():
            continue
        label = len(placed) + 1
        truth[box][mask] = label
        grown[box] |= ndi.binary_dilation(mask, full)
        placed.append((centre, float(semi.mean())))
    bright = np.concatenate([[20.0], rng.uniform(90, 170, len(placed))])
    tex = ndi.gaussian_filter(rng.normal(size=shape), 1.2)
    tex /= max(float(tex.std()), 1e-9)
    img = bright[truth] * (1.0 + 0.12 * tex * (truth > 0))
    img = ndi.gaussian_filter(img.astype(np.float32), blur)
    img = img * bias_field(shape, "random", bias, seed + 11)
    img = img + noise * np.sqrt(np.maximum(img, 1.0) / 20.0) * rng.normal(size=shape)
    return img.astype(np.float32), truth
