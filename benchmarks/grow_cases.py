"""Cases for benchmarks/grow_bench.py: the shared CT organs and four synthetic volumes.

Every case is ``(image, truth, spacing)`` with ``truth`` an integer object map (0 = not an
object); :func:`draw_seeds` paints the seeds the same way on all of them: per object three
3×3 discs on slices (along the last axis) at 25/50/75 % of its extent, centred on the object's
deepest point in that slice, plus background dots on a sparse grid far from every object.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import ndimage as ndi

TOTALSEG = Path("/work/shared/data/totalseg")
BACKGROUND = 255  # the seed value of the background dots


def ct_case(min_voxels=500):
    """The shared CT and its organs of ≥ ``min_voxels`` voxels (others become 0); or None."""
    import nibabel as nib

    ct, seg = TOTALSEG / "example_ct_sm.nii.gz", TOTALSEG / "example_seg.nii.gz"
    if not (ct.exists() and seg.exists()):
        return None
    img = np.asarray(nib.load(ct).dataobj).astype(np.float32)
    lab = np.asarray(nib.load(seg).dataobj).astype(np.int32)
    ids, counts = np.unique(lab, return_counts=True)
    keep = ids[(ids != 0) & (counts >= min_voxels)]
    truth = np.where(np.isin(lab, keep), lab, 0)
    # unlabelled structures (small organs) are not objects, but they are not far background
    # either: the background dots keep away from every labelled voxel
    return img, truth, (3.0, 3.0, 3.0), lab > 0


def draw_seeds(truth, *, occupied=None, far=5, step=8, zstep=4):
    """Seeds: 3 small discs per object, background dots ``far`` voxels away from objects."""
    seeds = np.zeros(truth.shape, np.int32)
    for obj in np.unique(truth[truth > 0]):
        m = truth == obj
        zs = np.flatnonzero(m.any(axis=(0, 1)))
        for frac in (0.25, 0.5, 0.75):
            z = int(zs[np.argmin(np.abs(zs - (zs[0] + frac * (zs[-1] - zs[0]))))])
            sl = m[:, :, z]
            x, y = np.unravel_index(np.argmax(ndi.distance_transform_edt(sl)), sl.shape)
            disc = np.zeros_like(sl)
            disc[max(x - 1, 0):x + 2, max(y - 1, 0):y + 2] = True
            seeds[:, :, z][disc & sl] = obj
    away = ndi.distance_transform_edt(~(truth > 0 if occupied is None else occupied)) > far
    grid = np.zeros(truth.shape, bool)
    grid[::step, ::step, ::zstep] = True
    seeds[grid & away & (seeds == 0)] = BACKGROUND
    return seeds


def _noise(shape, sd, rng):
    return rng.normal(0.0, sd, shape).astype(np.float32)


def _ball(shape, centre, radius):
    grid = np.ogrid[tuple(slice(0, s) for s in shape)]
    return sum((g - c) ** 2 for g, c in zip(grid, centre)) <= radius ** 2


def touching_case(n=64, seed=1):
    """Two touching boxes of equal mean (100), one smooth (noise 4), one textured (noise 30)."""
    rng = np.random.default_rng(seed)
    truth = np.zeros((n, n, n), np.int32)
    lo, mid, hi = n // 8, n // 2, n - n // 8
    truth[lo:mid, lo:hi, lo:hi] = 1
    truth[mid:hi, lo:hi, lo:hi] = 2
    img = np.where(truth > 0, 100.0, 20.0).astype(np.float32) + _noise(truth.shape, 4, rng)
    tex = ndi.gaussian_filter(rng.normal(0, 1, truth.shape), 0.7)
    img += np.where(truth == 2, 30 * tex / tex.std(), 0).astype(np.float32)
    return img, truth, (1.0, 1.0, 1.0), None


def lesion_case(n=64, seed=2, noise=10.0):
    """A lesion (mean 130) inside an organ (mean 100) in a darker body (40), noise 10."""
    rng = np.random.default_rng(seed)
    shape = (n, n, n)
    organ = _ball(shape, (n // 2,) * 3, n * 0.38)
    lesion = _ball(shape, (n // 2 + n // 10, n // 2, n // 2), n * 0.12)
    truth = np.where(lesion, 2, np.where(organ, 1, 0)).astype(np.int32)
    img = np.choose(truth, [40.0, 100.0, 130.0]).astype(np.float32)
    img = ndi.gaussian_filter(img, 1.0) + _noise(truth.shape, noise, rng)
    return img, truth, (1.0, 1.0, 1.0), None


def nuclei_case(n=64, count=14, seed=3):
    """3D instance nuclei: bright touching ellipsoid blobs, each its own object."""
    rng = np.random.default_rng(seed)
    shape = (n, n, n)
    field = np.zeros(shape, np.float32)
    owner = np.zeros(shape, np.int32)
    best = np.zeros(shape, np.float32)
    grid = np.ogrid[:n, :n, :n]
    for k in range(1, count + 1):
        centre = rng.uniform(n * 0.2, n * 0.8, 3)
        radii = rng.uniform(n * 0.08, n * 0.13, 3)
        r2 = sum(((g - c) / r) ** 2 for g, c, r in zip(grid, centre, radii))
        inside = r2 <= 1.0
        score = np.where(inside, 1.0 - r2, -1).astype(np.float32)
        win = score > best
        owner[win & inside] = k
        best = np.maximum(best, score)
        field = np.maximum(field, np.where(inside, 0.6 + 0.4 * (1 - r2), 0)).astype(np.float32)
    img = 200 * ndi.gaussian_filter(field, 1.0) + 20 + _noise(shape, 12, rng)
    present = np.unique(owner[owner > 0])
    truth = np.searchsorted(present, owner) + 1
    truth[owner == 0] = 0
    return img.astype(np.float32), truth.astype(np.int32), (1.0, 1.0, 1.0), None


def mr_bias_case(n=64, seed=4, noise=6.0):
    """Two MR-like tissues (grey 80 / white 110) in a head (CSF 40) under a smooth bias field."""
    rng = np.random.default_rng(seed)
    shape = (n, n, n)
    c = np.array(shape) / 2
    grid = np.ogrid[:n, :n, :n]
    r = np.sqrt(sum(((g - cc) / (n * 0.42)) ** 2 for g, cc in zip(grid, c)))
    wobble = ndi.gaussian_filter(rng.normal(0, 1, shape), 6)
    r = r + 0.6 * wobble / wobble.std() * 0.05
    truth = np.zeros(shape, np.int32)
    truth[r < 0.95] = 1          # grey matter shell
    truth[r < 0.6] = 2           # white matter core
    head = r < 1.05
    img = np.where(truth == 2, 110.0, np.where(truth == 1, 80.0, np.where(head, 40.0, 0.0)))
    x = np.linspace(-1, 1, n)
    bias = 1.0 + 0.25 * x[:, None, None] + 0.15 * x[None, :, None] ** 2
    img = ndi.gaussian_filter(img * bias, 0.8) + _noise(shape, noise, rng)
    return img.astype(np.float32), truth, (1.0, 1.0, 1.0), head


SYNTHETIC = {"touching equal mean": touching_case, "lesion in organ": lesion_case,
             "3D nuclei": nuclei_case, "MR bias field": mr_bias_case}


def timing_volume(n=256, seed=5):
    """A ``n³`` nuclei-like volume for the timing row (image, seeds)."""
    img, truth, _, _ = nuclei_case(n=n, count=40, seed=seed)
    return img, draw_seeds(truth, step=16, zstep=16)


# ---------------------------------------------------------------------------------------------
# A second generator of a different kind: a warped Voronoi tessellation ("organs" packed in a
# body) instead of analytic shapes.  Objects are irregular, touch on long faces, and their means
# are drawn from one overlapping range, so neighbours may differ by a few noise steps only;
# texture is correlated noise whose strength differs per object, and the scan is blurred
# (partial volume) and bias-modulated like a real one.


def voronoi_case(n=56, cells=9, seed=11, noise=8.0, contrast=(12.0, 40.0)):
    """Warped Voronoi cells in an ellipsoidal body: touching irregular objects, low contrast.

    Every cell is an object except one, left unlabelled (tissue no stroke names, as the CT's
    fat and muscle), so the background is not only outside the body.
    """
    rng = np.random.default_rng(seed)
    shape = (n, n, max(n * 3 // 4, 8))
    grid = np.stack(np.meshgrid(*[np.arange(s, dtype=np.float32) for s in shape],
                                indexing="ij"))
    warp = np.stack([ndi.gaussian_filter(rng.normal(0, 1, shape), n / 8) for _ in range(3)])
    warp *= (n / 10) / (warp.std() + 1e-9)
    pts = grid + warp
    centres = rng.uniform(0.2, 0.8, (cells + 1, 3)) * np.array(shape)
    d2 = np.stack([sum((pts[i] - c[i]) ** 2 for i in range(3)) for c in centres])
    cell = np.argmin(d2, axis=0)
    rel = (grid - (np.array(shape)[:, None, None, None] - 1) / 2) \
        / (0.45 * np.array(shape)[:, None, None, None])
    body = np.sum(rel ** 2, axis=0) <= 1.0
    truth = np.where(body, cell + 1, 0).astype(np.int32)
    truth[truth == cells + 1] = 0  # the unlabelled tissue cell
    means = 100.0 + np.cumsum(rng.uniform(*contrast, cells + 1)) * rng.choice([-1, 1], cells + 1)
    means = 100.0 + (means - means.mean()) * 0.5
    tex_sd = rng.uniform(0.0, 1.5, cells + 1) * noise
    img = np.where(body, means[cell], 0.0).astype(np.float32)
    tex = ndi.gaussian_filter(rng.normal(0, 1, shape), 1.0)
    tex /= tex.std() + 1e-9
    img += np.where(body, tex_sd[cell], 0.0).astype(np.float32) * tex.astype(np.float32)
    x = np.linspace(-1, 1, shape[0], dtype=np.float32)
    img *= (1.0 + 0.15 * x)[:, None, None]
    img = ndi.gaussian_filter(img, 0.7) + _noise(shape, noise, rng)
    present = np.unique(truth[truth > 0])
    remap = np.zeros(cells + 2, np.int32)
    remap[present] = np.arange(1, present.size + 1)
    return img.astype(np.float32), remap[truth], (1.0, 1.0, 1.0), None


VORONOI = {"voronoi cells A": lambda n=56: voronoi_case(n=n, seed=11),
           "voronoi cells B": lambda n=56: voronoi_case(n=n, cells=12, seed=12, noise=12.0)}
