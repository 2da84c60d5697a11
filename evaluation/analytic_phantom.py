"""An analytic multi-object phantom: exact labels at any point, sampled onto grids of any size.

The phantom lives in the box [0, 64]³ mm.  Objects are painted in priority order (a later object
overwrites an earlier one where they overlap), so :func:`label_at` gives the exact ground-truth
label at arbitrary millimetre coordinates:

====  ============  ===========================================================
 ID   name          shape
====  ============  ===========================================================
 1    sphere A      centre (24, 32, 32), radius 14
 2    sphere B      centre (40, 32, 32), radius 14 (overlaps A; B wins)
 3    sphere C      centre (32, 45, 32), radius 10 — meets A, B and background
 4    shell         ellipsoid shell, centre (32, 32, 32), semi-axes (30, 28, 27),
                    2.5 mm thick
 5    plate z       z ∈ [19, 21], x, y ∈ [8, 56] (2 mm: 1.5 voxels of a 48³
                    grid) — cuts A and B
 6    plate x       x ∈ [31, 33], y ∈ [12, 56], z ∈ [10, 50] — runs along the
                    A|B interface and through C and plate z
 7    rod           cylinder along y, axis (x, z) = (50, 46), radius 3, y ∈ [2, 62]
                    — pierces the shell
====  ============  ===========================================================

Anonymous background is 0.  The A|B|C and A|B|plate junctions (and anything touching the
background) give many cells whose 8 corners hold three or more distinct IDs.

A grid voxel ``ids[i, j, k]`` has its centre at ``((i, j, k) + 0.5) * spacing`` mm, so the
continuous voxel coordinate of a point x (mm) is ``x / spacing - 0.5`` — the convention of
:mod:`tagcast.renderer.sampling_reference` (voxel centres at integer coordinates).
"""

from __future__ import annotations

import numpy as np

BOX_MM = 64.0
OBJECT_NAMES = {1: "sphere A", 2: "sphere B", 3: "sphere C", 4: "shell", 5: "plate z",
                6: "plate x", 7: "rod"}


def _sphere(p, c, r):
    return np.sum((p - np.asarray(c)) ** 2, axis=-1) <= r * r


def _ellipsoid_shell(p, c, axes, thickness):
    q = (p - np.asarray(c)) / np.asarray(axes, float)
    rho = np.sqrt(np.sum(q * q, axis=-1))
    # radial thickness measured along the smallest semi-axis keeps it ~uniform for a near-sphere
    inner = 1.0 - thickness / min(axes)
    return (rho <= 1.0) & (rho >= inner)


def _box(p, lo, hi):
    return np.all((p >= np.asarray(lo)) & (p <= np.asarray(hi)), axis=-1)


def _rod_y(p, xz, r, y_lo, y_hi):
    d2 = (p[..., 0] - xz[0]) ** 2 + (p[..., 2] - xz[1]) ** 2
    return (d2 <= r * r) & (p[..., 1] >= y_lo) & (p[..., 1] <= y_hi)


def label_at(points_mm) -> np.ndarray:
    """Exact phantom label (uint8) at each point; ``points_mm`` has shape (..., 3) in mm.

    >>> label_at([[24, 32, 32], [40, 32, 32], [0, 0, 0], [32.0, 32, 32]]).tolist()
    [1, 2, 0, 6]
    """
    p = np.asarray(points_mm, dtype=np.float64)
    if p.shape[-1] != 3:
        raise ValueError(f"points_mm must have shape (..., 3), got {p.shape}")
    out = np.zeros(p.shape[:-1], np.uint8)
    painters = (
        (4, lambda q: _ellipsoid_shell(q, (32, 32, 32), (30, 28, 27), 2.5)),
        (1, lambda q: _sphere(q, (24, 32, 32), 14.0)),
        (2, lambda q: _sphere(q, (40, 32, 32), 14.0)),
        (3, lambda q: _sphere(q, (32, 45, 32), 10.0)),
        (5, lambda q: _box(q, (8, 8, 19.0), (56, 56, 21.0))),
        (6, lambda q: _box(q, (31.0, 12, 10), (33.0, 56, 50))),
        (7, lambda q: _rod_y(q, (50, 46), 3.0, 2, 62)),
    )
    for label, inside in painters:
        out[inside(p)] = label
    return out


def grid_spacing(shape) -> tuple[float, float, float]:
    """Millimetres per voxel for a grid of ``shape`` spanning the phantom box."""
    shape = _shape3(shape)
    return tuple(BOX_MM / n for n in shape)


def voxel_to_mm(points_voxel, shape) -> np.ndarray:
    """Continuous voxel coordinates (centres at integers) → mm."""
    return (np.asarray(points_voxel, float) + 0.5) * np.array(grid_spacing(shape))


def make_grid(shape, *, supersample: int = 1) -> np.ndarray:
    """The phantom as a (X, Y, Z) uint8 label grid spanning the box.

    ``supersample=1`` point-samples :func:`label_at` at the voxel centres.  ``supersample=k``
    (e.g. 4) labels each voxel by majority over k³ evenly spaced points inside it (ties → the
    smaller label), like downsampling a k× high-resolution ground truth.
    """
    shape = _shape3(shape)
    k = int(supersample)
    if k < 1:
        raise ValueError(f"supersample must be >= 1, got {supersample}")
    s = np.array(grid_spacing(shape))
    sub = (np.arange(k) + 0.5) / k                                   # offsets inside a voxel
    out = np.empty(shape, np.uint8)
    yz = np.stack(np.meshgrid(np.arange(shape[1]), np.arange(shape[2]), indexing="ij"), -1)
    n_lab = max(OBJECT_NAMES) + 1
    for i in range(shape[0]):                                        # one x-slab at a time
        if k == 1:
            pts = np.concatenate([np.full(yz.shape[:2] + (1,), i + 0.5), yz + 0.5], -1) * s
            out[i] = label_at(pts)
            continue
        ox, oy, oz = np.meshgrid(sub, sub, sub, indexing="ij")
        off = np.stack([ox, oy, oz], -1).reshape(-1, 3)                # (k³, 3)
        base = np.concatenate([np.full(yz.shape[:2] + (1,), float(i)), yz], -1)  # (Y, Z, 3)
        pts = (base[:, :, None, :] + off[None, None]) * s
        lab = label_at(pts).reshape(-1, k ** 3).astype(np.int64)       # (Y*Z, k³)
        counts = np.zeros((lab.shape[0], n_lab), np.int32)
        np.add.at(counts, (np.repeat(np.arange(lab.shape[0]), k ** 3), lab.ravel()), 1)
        out[i] = counts.argmax(axis=1).reshape(shape[1], shape[2]).astype(np.uint8)
    return out


def random_points(n: int, shape, *, seed: int = 0) -> np.ndarray:
    """``n`` uniform random points in continuous voxel coordinates inside [0, n_axis - 1]³.

    Kept off the half-voxel border so every point has a full interior cell (no clamping).
    """
    shape = _shape3(shape)
    rng = np.random.default_rng(seed)
    return rng.uniform(0.0, 1.0, (int(n), 3)) * (np.array(shape) - 1)


def _shape3(shape) -> tuple[int, int, int]:
    if np.isscalar(shape):
        shape = (int(shape),) * 3
    shape = tuple(int(v) for v in shape)
    if len(shape) != 3 or min(shape) < 2:
        raise ValueError(f"shape must be 3 sizes >= 2, got {shape}")
    return shape  # type: ignore[return-value]
