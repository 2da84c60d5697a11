"""A third synthetic generator for the correction benchmark: branching tubular trees.

The two earlier generators draw compact objects — boxes, balls and ellipsoids
(:mod:`benchmarks.grow_cases`, :mod:`benchmarks.nuclei_phantom`) and warped Voronoi cells
(``grow_cases.voronoi_case``).  This one draws **thin branching trees** (vessels, ducts,
neurites): objects a few voxels thick and tens of voxels long, whose fronts must follow a tube,
that touch each other where they cross, and whose contrast fades towards their tips.  It is
written down here, as a recipe, before any grow method was run on what it makes:

1. **A fine grid.**  Everything is drawn on a grid ``FINE`` = 2× finer than the output along
   each axis, in mm (``spacing / 2`` per fine voxel).
2. **A host.**  ``host="organ"``: an ellipsoid of semi-axes ``0.46 ×`` the extent, centred
   (parenchyma); ``host="field"``: the whole box (a microscopy field).
3. **Trees.**  Each tree is grown by recursive bifurcation from a root:
   * organ: the root lies on the ellipsoid at ``0.95 ×`` a random direction, the first
     direction points to the centre, turned by up to 30°; field: the root is a soma, a ball of
     ``soma_mm`` radius at a random point of the central 60 %, with ``primaries`` first
     branches in random directions;
   * a branch of radius ``r`` runs ``r × U(lengths)`` mm, bent once at its middle by a
     perpendicular offset of up to 15 % of its length (tortuosity); near the host's boundary
     (relative radius > 0.8) half a unit vector towards the centre is added to its direction;
   * at its end it splits in two (Murray's law): radii ``r₁ = r / (1 + k³)^(1/3)``,
     ``r₂ = k r₁`` with ``k ~ U(0.6, 1)``, turned by ``U(20°, 40°)`` and ``U(30°, 60°)`` to
     opposite sides in a random plane through the parent's direction;
   * a branch stops (is not drawn) when its end leaves the host (the field: its box), and splitting stops at radius
     ``r_min`` or depth ``max_depth``.
4. **Rasterised** as capsules (every fine voxel within ``r`` of a branch's two pieces); the
   first tree drawn keeps a voxel, so trees touch where they cross and never overlap.  The last
   ``distractors`` trees are drawn the same way but are **not objects** (truth 0): tissue no
   stroke names, as the unlabelled Voronoi cell.
5. **Intensity** on the fine grid: ``outside`` beyond the host, ``host_mean`` in it with a
   texture (Gaussian noise smoothed by 1.5 fine voxels, SD ``texture``); every tree its own
   mean (``means``), falling linearly along its depth to ``1 − fade`` of it at ``max_depth``
   (a contrast bolus thinning out, a neurite dimming).
6. **Partial volume**: 2×2×2 block means of the image, block majority of the labels (ties to
   the lower id, 0 first), so branches thinner than a voxel fade in the image and may leave the
   truth.
7. **Acquisition**: a Gaussian blur of ``blur`` voxels per axis (the point-spread function), a
   smooth multiplicative field ``1 + bias × g`` (``g``: Gaussian noise smoothed by a quarter of
   the extent, scaled to [-1, 1]), then noise: ``"gaussian"`` (CT-like, SD ``noise``),
   ``"rician"`` (MR magnitude: √((s + n₁)² + n₂²), each n of SD ``noise``) or ``"poisson"``
   (photon counts at ``1 / noise²`` per unit intensity, plus Gaussian read noise of ``noise / 2``).
8. Objects of fewer than ``MIN_VOXELS`` voxels after all this are left out (truth 0) and kept
   off the background dots; the rest keep their tree numbers 1…K.

Everything is drawn from ``numpy.random.default_rng(seed)``: the same arguments give the same
arrays.  :data:`CASES` are the settings the tenth held-out group uses.

>>> img, truth, spacing, occupied = vessel_case("synthetic vessel trees CT", scale=0.5)
>>> img.shape == truth.shape, spacing, int(truth.max()) <= 3
(True, (1.6, 1.6, 3.0), True)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage as ndi

FINE = 2              # fine grid voxels per output voxel along each axis
MIN_VOXELS = 100      # an object smaller than this after the preparation is left out


@dataclass(frozen=True)
class TreeSetting:
    """One case's recipe values (see the module docstring, steps 1–7)."""

    shape: tuple            # output voxels (x, y, z)
    spacing: tuple          # output mm per voxel
    host: str               # "organ" or "field"
    trees: int              # labelled trees
    distractors: int        # unlabelled trees drawn after them
    r0: tuple               # first radius range, mm
    r_min: float            # no split below this radius, mm
    max_depth: int
    lengths: tuple          # branch length range, in radii
    means: tuple            # per tree (labelled, then distractors)
    outside: float
    host_mean: float
    texture: float
    fade: float
    blur: tuple             # voxels per axis
    bias: float
    noise_kind: str
    noise: float
    seed: int
    soma_mm: float = 0.0
    primaries: int = 0
    note: str = field(default="", compare=False)


CASES = {
    "synthetic vessel trees CT": TreeSetting(
        shape=(96, 96, 40), spacing=(0.8, 0.8, 1.5), host="organ", trees=3, distractors=1,
        r0=(2.2, 3.0), r_min=0.6, max_depth=6, lengths=(6.0, 10.0),
        means=(1.00, 0.80, 0.22, 0.75), outside=0.0, host_mean=0.50, texture=0.04, fade=0.25,
        blur=(0.5, 0.5, 0.7), bias=0.06, noise_kind="gaussian", noise=0.07, seed=101,
        note="contrast CT of an organ: two bright trees (arterial, portal), a dark duct tree "
             "under the parenchyma, one unlabelled bright tree"),
    "synthetic vessel trees MR": TreeSetting(
        shape=(80, 80, 56), spacing=(1.0, 1.0, 1.0), host="organ", trees=4, distractors=0,
        r0=(2.0, 2.8), r_min=0.7, max_depth=5, lengths=(6.0, 11.0),
        means=(0.95, 0.12, 0.80, 0.20), outside=0.02, host_mean=0.50, texture=0.05, fade=0.20,
        blur=(0.6, 0.6, 0.6), bias=0.30, noise_kind="rician", noise=0.07, seed=202,
        note="MR angiography-like: two bright (inflow) and two dark (flow void) trees, a "
             "strong coil bias, Rician noise"),
    "synthetic neurites": TreeSetting(
        shape=(96, 96, 36), spacing=(1.0, 1.0, 1.0), host="field", trees=4, distractors=1,
        r0=(1.4, 2.0), r_min=0.55, max_depth=4, lengths=(7.0, 12.0),
        means=(0.90, 0.70, 0.80, 0.60, 0.75), outside=0.10, host_mean=0.10, texture=0.03,
        fade=0.45, blur=(0.8, 0.8, 1.6), bias=0.20, noise_kind="poisson", noise=0.08,
        seed=303, soma_mm=3.5, primaries=3,
        note="fluorescence microscopy of neurons: somata with dimming dendrites, an "
             "anisotropic point-spread function, photon noise; voxel units"),
}


# ---------------------------------------------------------------------------------------------
# the trees, as capsules in mm


def _unit(v):
    return v / (np.linalg.norm(v) + 1e-12)


def _turn(d, angle, rng, plane=None):
    """``d`` turned by ``angle`` (radians) in ``plane`` (a unit vector ⟂ d; random if None)."""
    if plane is None:
        plane = _unit(np.cross(d, rng.normal(size=3)))
    return _unit(np.cos(angle) * d + np.sin(angle) * plane), plane


def _inside(p, centre, semi, box=False):
    """The squared relative radius of ``p``: in the ellipsoid (or, ``box``, the box's max-norm)
    of half-axes ``semi`` about ``centre``; > 1 is outside."""
    rel = np.abs((p - centre) / semi)
    return float(np.max(rel) ** 2 if box else np.sum(rel ** 2))


def _branches(s: TreeSetting, root, direction, radius, depth, centre, semi, rng, out):
    """Append (a, b, radius, depth) pieces of one branch and its children to ``out``."""
    length = radius * rng.uniform(*s.lengths)
    box = s.host == "field"
    if _inside(root, centre, semi, box) > 0.64:      # near the boundary: turn towards the centre
        direction = _unit(direction + 0.5 * _unit(centre - root))
    end = root + direction * length
    if _inside(end, centre, semi, box) > 1.0:
        return
    mid = (root + end) / 2 + _unit(np.cross(direction, rng.normal(size=3))) \
        * rng.uniform(0.0, 0.15) * length
    out.append((root, mid, radius, depth))
    out.append((mid, end, radius, depth))
    if radius < s.r_min or depth >= s.max_depth:
        return
    k = rng.uniform(0.6, 1.0)
    r1 = radius / (1.0 + k ** 3) ** (1.0 / 3.0)
    d1, plane = _turn(direction, np.radians(rng.uniform(20, 40)), rng)
    d2, _ = _turn(direction, -np.radians(rng.uniform(30, 60)), rng, plane)
    _branches(s, end, d1, r1, depth + 1, centre, semi, rng, out)
    _branches(s, end, d2, k * r1, depth + 1, centre, semi, rng, out)


def _tree(s: TreeSetting, centre, semi, extent, rng):
    """The pieces of one tree, and its soma (centre, radius) or None."""
    out = []
    if s.host == "organ":
        u = _unit(rng.normal(size=3))
        root = centre + 0.95 * semi * u
        d, _ = _turn(_unit(centre - root), np.radians(rng.uniform(0, 30)), rng)
        _branches(s, root, d, rng.uniform(*s.r0), 0, centre, semi, rng, out)
        return out, None
    soma = extent * rng.uniform(0.2, 0.8, 3)
    for _ in range(s.primaries):
        d = _unit(rng.normal(size=3))
        _branches(s, soma + d * s.soma_mm * 0.8, d, rng.uniform(*s.r0), 0, centre, semi, rng,
                  out)
    return out, (soma, s.soma_mm)


def _segment_distance(pts, a, b):
    ab = b - a
    t = np.clip(((pts - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(pts - (a + t[..., None] * ab), axis=-1)


def _draw_piece(labels, depth_map, value, a, b, radius, depth, step):
    """Fine voxels within ``radius`` of the piece a–b, not yet taken, get ``value``."""
    lo = np.maximum(np.floor((np.minimum(a, b) - radius) / step).astype(int), 0)
    hi = np.minimum(np.ceil((np.maximum(a, b) + radius) / step).astype(int) + 1, labels.shape)
    if np.any(hi <= lo):
        return
    axes = [(np.arange(lo[i], hi[i]) + 0.5) * step[i] for i in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1)
    box = tuple(slice(lo[i], hi[i]) for i in range(3))
    hit = (_segment_distance(pts, a, b) <= radius) & (labels[box] == 0)
    labels[box][hit] = value
    depth_map[box][hit] = depth


def _draw_ball(labels, depth_map, value, c, radius, step):
    _draw_piece(labels, depth_map, value, c, c, radius, 0, step)


# ---------------------------------------------------------------------------------------------
# the case


def _host_mask(s: TreeSetting, fine_shape, step, centre, semi):
    if s.host == "field":
        return np.ones(fine_shape, bool)
    axes = [(np.arange(n) + 0.5) * st for n, st in zip(fine_shape, step)]
    g = np.meshgrid(*axes, indexing="ij")
    return sum(((g[i] - centre[i]) / semi[i]) ** 2 for i in range(3)) <= 1.0


def _acquire(img, s: TreeSetting, rng):
    """Step 7: blur, bias field, noise (float32)."""
    img = ndi.gaussian_filter(img, s.blur)
    g = ndi.gaussian_filter(rng.normal(size=img.shape), [n / 4 for n in img.shape])
    g = g / (np.abs(g).max() + 1e-12)
    img = img * (1.0 + s.bias * g)
    if s.noise_kind == "gaussian":
        img = img + rng.normal(0, s.noise, img.shape)
    elif s.noise_kind == "rician":
        img = np.hypot(img + rng.normal(0, s.noise, img.shape), rng.normal(0, s.noise, img.shape))
    elif s.noise_kind == "poisson":
        gain = 1.0 / s.noise ** 2
        img = rng.poisson(np.clip(img, 0, None) * gain) / gain \
            + rng.normal(0, s.noise / 2, img.shape)
    else:
        raise ValueError(f"unknown noise kind {s.noise_kind!r}")
    return img.astype(np.float32)


def make_trees(s: TreeSetting):
    """``(image, truth, spacing, occupied, info)`` of the recipe ``s`` (module docstring).

    ``info``: per tree its pieces and fine voxels drawn, and the ids left out for size."""
    rng = np.random.default_rng(s.seed)
    spacing = np.asarray(s.spacing, float)
    step = spacing / FINE
    fine_shape = tuple(int(n) * FINE for n in s.shape)
    extent = np.asarray(s.shape, float) * spacing
    centre, semi = extent / 2, 0.46 * extent
    host = _host_mask(s, fine_shape, step, centre, semi)
    labels = np.zeros(fine_shape, np.int32)
    depth = np.zeros(fine_shape, np.float32)
    pieces = []
    for t in range(s.trees + s.distractors):
        parts, soma = _tree(s, centre, semi if s.host == "organ" else 0.5 * extent, extent, rng)
        if soma is not None:
            _draw_ball(labels, depth, t + 1, soma[0], soma[1], step)
        for a, b, r, dep in parts:
            _draw_piece(labels, depth, t + 1, a, b, r, dep, step)
        pieces.append(len(parts))
    tex = ndi.gaussian_filter(rng.normal(size=fine_shape), 1.5)
    tex *= s.texture / (tex.std() + 1e-12)
    img = np.where(host, s.host_mean + tex, s.outside).astype(np.float32)
    for t in range(s.trees + s.distractors):
        m = labels == t + 1
        img[m] = s.means[t] * (1.0 - s.fade * depth[m] / max(s.max_depth, 1))
    from benchmarks.scan_loaders import block_majority, block_mean
    coarse = block_mean(img, (FINE,) * 3)
    every = block_majority(labels, (FINE,) * 3)
    every[every > s.trees] = 0                      # the distractors are not objects
    ids, counts = np.unique(every[every > 0], return_counts=True)
    small = [int(i) for i, c in zip(ids, counts) if c < MIN_VOXELS]
    truth = np.where(np.isin(every, small), 0, every).astype(np.int32)
    image = _acquire(coarse, s, rng)
    occupied = (every > 0) if small else None
    info = {"pieces": pieces, "fine_voxels": [int(np.count_nonzero(labels == t + 1))
                                              for t in range(s.trees + s.distractors)],
            "left_out": small}
    return image, truth, tuple(float(v) for v in spacing), occupied, info


def vessel_case(name: str, scale: float = 1.0):
    """``(image, truth, spacing, occupied)`` of :data:`CASES` ``name``; ``scale`` < 1 shrinks
    the grid (coarser voxels, same mm extent) for quick runs and tests."""
    s = CASES[name]
    if scale != 1.0:
        from dataclasses import replace
        s = replace(s, shape=tuple(max(8, int(round(n * scale))) for n in s.shape),
                    spacing=tuple(v / scale for v in s.spacing))
    return make_trees(s)[:4]
