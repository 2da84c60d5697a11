"""Measurements a clinician takes in the viewer: the ruler (distance in mm) and region statistics
(voxels, mL, mean / SD / min / max intensity) of an object or of a box or circle drawn in a slice.

Pure numpy on the model's arrays, no GL and no UI, so the panel, the CLI and the tests share one
definition.  Voxel coordinates are continuous (voxel centres at integers, the volume's ``affine``
maps them to RAS millimetres); slice-image coordinates are (row, col) pixels as
:mod:`tagcast.model.slices` lays them out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tagcast.errors import TagcastError
from tagcast.model import slices


# ---- the ruler ----------------------------------------------------------------------------------
def voxel_to_world(affine, ijk) -> np.ndarray:
    """RAS millimetres of continuous voxel coordinates ``ijk`` (one point or (N, 3))."""
    p = np.asarray(ijk, float)
    a = np.asarray(affine, float)
    return p @ a[:3, :3].T + a[:3, 3]


def distance_mm(affine, ijk_a, ijk_b) -> float:
    """The ruler: distance in millimetres between two voxel positions (spacing and any rotation
    or shear of the affine included)."""
    return float(np.linalg.norm(voxel_to_world(affine, ijk_b) - voxel_to_world(affine, ijk_a)))


def slice_point_to_voxel(view: str, row: float, col: float, index: int, volume_shape) -> np.ndarray:
    """Continuous voxel coordinates of slice-image position (row, col) on plane ``index``
    (the inverse of how :func:`tagcast.model.slices.extract` lays a plane out, without rounding)."""
    a, b = slices.IN_PLANE[view]
    ijk = np.zeros(3)
    ijk[slices.fixed_axis(view)] = index
    ijk[a] = volume_shape[a] - 1 - col  # radiological: columns and rows both run backwards
    ijk[b] = volume_shape[b] - 1 - row
    return ijk


def pixel_ray(camera, x: float, y: float, width: float, height: float):
    """(origin, unit direction) in RAS mm of the ray through view position (x, y), x right and
    y down in a ``width`` × ``height`` view — the ray the raymarcher casts for that pixel."""
    if width <= 0 or height <= 0:
        raise TagcastError(f"view of {width}x{height}: no rays")
    inv = np.linalg.inv(camera.projection_matrix(width / height) @ camera.view_matrix())
    ndc = np.array([x / width * 2 - 1, 1 - y / height * 2])
    near = inv @ np.array([ndc[0], ndc[1], -1.0, 1.0])
    far = inv @ np.array([ndc[0], ndc[1], 1.0, 1.0])
    a, b = near[:3] / near[3], far[:3] / far[3]
    d = b - a
    return a, d / np.linalg.norm(d)


def surface_point(labels, affine, origin, direction, value: int, *, step_vox: float = 0.25):
    """Where the ray (RAS mm ``origin`` + t · ``direction``) first enters object ``value``: the
    ruler's end on a surface in the 3D view.  Continuous voxel coordinates, or None if it misses.

    The ray is walked in steps of ``step_vox`` of the smallest voxel side inside the volume's box
    and the nearest voxel's label is read (the `nearest` rule)."""
    compact = labels.compact_of(int(value))
    shape = np.array(labels.ids.shape[:3])
    inv = np.linalg.inv(np.asarray(affine, float))
    o = inv[:3, :3] @ np.asarray(origin, float) + inv[:3, 3]
    d = inv[:3, :3] @ np.asarray(direction, float)           # voxels per mm
    with np.errstate(divide="ignore", invalid="ignore"):
        t0, t1 = (-0.5 - o) / d, (shape - 0.5 - o) / d
    t_near = np.nanmax(np.minimum(t0, t1))
    t_far = np.nanmin(np.maximum(t0, t1))
    t_near = max(t_near, 0.0)
    if not t_near < t_far:
        return None
    mm_step = step_vox / max(float(np.linalg.norm(d, ord=np.inf)), 1e-12)
    ts = np.arange(t_near, t_far, mm_step)
    pts = o + ts[:, None] * d
    idx = np.clip(np.floor(pts + 0.5).astype(np.int64), 0, shape - 1)
    hit = np.nonzero(labels.ids[idx[:, 0], idx[:, 1], idx[:, 2]] == compact)[0]
    return pts[hit[0]] if len(hit) else None


# ---- regions ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RegionStats:
    """What the statistics readout shows for a region."""

    voxels: int
    ml: float            # voxels × voxel volume (a drawn region is one slice thick)
    mean: float
    sd: float            # population standard deviation (numpy's default, ddof = 0)
    min: float
    max: float
    units: str = ""      # "HU" for CT

    def text(self) -> str:
        """One line, e.g. ``1234 voxels, 12.3 mL, mean 45.6 ± 7.8 HU (min -10, max 90)``."""
        if not self.voxels:
            return "empty region"
        u = f" {self.units}" if self.units else ""
        return (f"{self.voxels} voxels, {self.ml:.2f} mL, mean {self.mean:.1f} ± {self.sd:.1f}{u} "
                f"(min {self.min:g}, max {self.max:g})")


def statistics(values: np.ndarray, voxel_ml: float, *, units: str = "") -> RegionStats:
    """Statistics of the intensities ``values`` of a region's voxels (each ``voxel_ml`` mL)."""
    v = np.asarray(values, np.float64).ravel()
    if not v.size:
        return RegionStats(0, 0.0, float("nan"), float("nan"), float("nan"), float("nan"), units)
    return RegionStats(int(v.size), float(v.size * voxel_ml), float(v.mean()), float(v.std()),
                       float(v.min()), float(v.max()), units)


def voxel_ml(spacing) -> float:
    """Millilitres of one voxel of ``spacing`` (mm)."""
    return float(np.prod(np.asarray(spacing, float)[:3])) / 1000.0


def object_statistics(volume, labels, value: int, *, units: str | None = None) -> RegionStats:
    """Statistics of object ``value``'s voxels (its file label value) in ``volume``; ``units``
    (default: the volume's metadata ``units``) labels the intensities."""
    mask = labels.ids == labels.compact_of(int(value))
    return statistics(volume.data[mask], voxel_ml(volume.spacing),
                      units=_units(volume) if units is None else units)


def box_mask(image_shape, p0, p1) -> np.ndarray:
    """Pixels of a slice image inside the box with corners ``p0``, ``p1`` ((row, col), inclusive,
    in either order)."""
    (r0, c0), (r1, c1) = p0, p1
    rows, cols = np.ogrid[:image_shape[0], :image_shape[1]]
    return ((rows >= min(r0, r1) - 0.5) & (rows <= max(r0, r1) + 0.5)
            & (cols >= min(c0, c1) - 0.5) & (cols <= max(c0, c1) + 0.5))


def circle_mask(image_shape, centre, edge, pixel_mm=(1.0, 1.0)) -> np.ndarray:
    """Pixels of a slice image within the circle about ``centre`` through ``edge`` ((row, col));
    round in millimetres (``pixel_mm`` = mm per row, mm per column)."""
    sr, sc = (float(s) for s in pixel_mm)
    radius = np.hypot((edge[0] - centre[0]) * sr, (edge[1] - centre[1]) * sc)
    rows, cols = np.ogrid[:image_shape[0], :image_shape[1]]
    return ((rows - centre[0]) * sr) ** 2 + ((cols - centre[1]) * sc) ** 2 <= radius ** 2 + 1e-9


def slice_region_statistics(volume, view: str, index: int, mask2d: np.ndarray, *,
                            units: str | None = None) -> RegionStats:
    """Statistics of the pixels ``mask2d`` of plane ``index`` of ``view`` (a drawn box or circle);
    ``units`` as for :func:`object_statistics`."""
    image = slices.extract(volume.data, view, int(index))
    if mask2d.shape != image.shape[:2]:
        raise TagcastError(f"region of {mask2d.shape} pixels on a {image.shape[:2]} {view} slice")
    return statistics(image[mask2d], voxel_ml(volume.spacing),
                      units=_units(volume) if units is None else units)


def object_bounds(labels, values) -> tuple[np.ndarray, np.ndarray] | None:
    """Voxel index box (lo, hi inclusive) holding every voxel of the objects ``values``; None
    when none of them has a voxel."""
    compact = [labels.compact_of(int(v)) for v in values]
    mask = np.isin(labels.ids, compact)
    if not mask.any():
        return None
    lo, hi = [], []
    for axis in range(3):
        present = np.nonzero(mask.any(axis=tuple(a for a in range(3) if a != axis)))[0]
        lo.append(int(present[0]))
        hi.append(int(present[-1]))
    return np.array(lo), np.array(hi)


def _units(volume) -> str:
    return str((volume.metadata or {}).get("units", "") or "")
