"""A box's or circle's statistics drawn in a slice of a brick-cache scene, measured on level 0.

The measuring tools draw on the state's coarse level (each voxel 2^L × 2^L of the file's in the
plane), so figures made there are of averaged voxels: a min and max of a level-2 CT never reach
the file's, the voxel count is the coarse grid's.  Here the same drawn region is laid on level
0's grid and its voxels read from the file — the plane's chunks one at a time, on a thread
(:class:`~tagcast.viewer.level0_job.Level0Job`), the window drawing on:

- a box: the level-0 voxels under the coarse voxels it holds (a coarse voxel ``i`` covers
  level-0 voxels ``[i·2^L, (i+1)·2^L)``);
- a circle: the level-0 voxels whose centres lie within the same circle in mm (its centre and
  radius as drawn, on level 0's finer raster).

The plane is the level-0 plane the slice view shows: the fine cursor's where the coarse plane
is the cursor's, else the middle of the coarse plane.
"""

from __future__ import annotations

import numpy as np

from tagcast.model import measure, slices
from tagcast.viewer.level0_job import Level0Job, chunk_boxes


def plane0(state, fine, view: str, index: int) -> int:
    """The level-0 plane of coarse plane ``index`` of ``view`` the slice view shows."""
    axis = slices.fixed_axis(view)
    if int(state.cursor[axis]) == int(index):
        return int(fine.cursor(state)[axis])
    return int(min(index * fine.factor + fine.factor // 2, fine.shape0[axis] - 1))


def region0(m, coarse_shape, coarse_spacing, fine, spacing0):
    """(box, inside) of measurement ``m`` (kind box or circle, coarse picture positions) on
    level 0: ``box`` the (x, y, z) slices of the plane part holding it, ``inside(a, b)`` (level-0
    in-plane voxel index arrays, broadcast) True where a voxel is in the region."""
    a, b = slices.IN_PLANE[m.view]
    f = fine.factor
    r0, c0 = (int(round(v)) for v in m.p0)
    r1, c1 = (int(round(v)) for v in m.p1)
    # the corners as coarse voxels (pixel centres: columns and rows both run backwards)
    va = [coarse_shape[a] - 1 - c for c in (c0, c1)]
    vb = [coarse_shape[b] - 1 - r for r in (r0, r1)]
    n0 = fine.shape0
    if m.kind == "box":
        lo = (min(va) * f, min(vb) * f)
        hi = (min((max(va) + 1) * f, n0[a]), min((max(vb) + 1) * f, n0[b]))

        def inside(ia, ib):
            return np.ones(np.broadcast_shapes(np.shape(ia), np.shape(ib)), bool)
    else:
        # the centre in level-0 voxel coordinates; the radius in mm as circle_mask measures it
        ca, cb = (va[0] + 0.5) * f - 0.5, (vb[0] + 0.5) * f - 0.5
        coarse_mm = slices.pixel_spacing(coarse_spacing, m.view)          # (row, col) mm
        radius = float(np.hypot((r1 - r0) * coarse_mm[0], (c1 - c0) * coarse_mm[1]))
        sa, sb = float(spacing0[a]), float(spacing0[b])
        lo = (max(int(np.floor(ca - radius / sa)), 0), max(int(np.floor(cb - radius / sb)), 0))
        hi = (min(int(np.ceil(ca + radius / sa)) + 1, n0[a]),
              min(int(np.ceil(cb + radius / sb)) + 1, n0[b]))

        def inside(ia, ib):
            return ((ia - ca) * sa) ** 2 + ((ib - cb) * sb) ** 2 <= radius ** 2 + 1e-9
    box = [None, None, None]
    box[slices.fixed_axis(m.view)] = slice(m.level0_plane, m.level0_plane + 1)
    box[a], box[b] = slice(int(lo[0]), int(hi[0])), slice(int(lo[1]), int(hi[1]))
    return tuple(box), inside


def measure_region0(image_path, m, coarse_shape, coarse_spacing, fine, spacing0, *, units="",
                    progress=None):
    """:class:`~tagcast.model.measure.RegionStats` of measurement ``m`` on level 0 of the image
    (its chunks read one at a time); ``progress(fraction)`` after each chunk."""
    from tagcast.io.zarr_io import LevelReader

    reader = LevelReader(image_path, level=0)
    box, inside = region0(m, coarse_shape, coarse_spacing, fine, spacing0)
    a, b = slices.IN_PLANE[m.view]
    parts = [p for p in chunk_boxes(reader.shape, reader.chunks, box)
             if all(s.stop > s.start for s in p)]
    values = []
    for done, part in enumerate(parts, start=1):
        plane = np.asarray(reader.read(part)).squeeze(axis=slices.fixed_axis(m.view))
        ia = np.arange(part[a].start, part[a].stop)[:, None]
        ib = np.arange(part[b].start, part[b].stop)[None, :]
        values.append(plane[inside(ia, ib)].astype(np.float64))
        if progress is not None:
            progress(done / len(parts))
    v = np.concatenate(values) if values else np.zeros(0)
    return measure.statistics(v, measure.voxel_ml(spacing0), units=units)


class Level0Region(Level0Job):
    """:func:`measure_region0` on its own thread: ``result`` the level-0 RegionStats."""

    thread_name = "tagcast-level0-region"

    def __init__(self, image_path, m, coarse_shape, coarse_spacing, fine, spacing0, units=""):
        super().__init__()
        self.args = (image_path, m, tuple(coarse_shape), tuple(coarse_spacing), fine,
                     tuple(spacing0))
        self.units = units
        self._start()

    def measure(self, progress):
        return measure_region0(*self.args, units=self.units, progress=progress)


def start_for(state, m, units: str = "") -> Level0Region | None:
    """The level-0 measurement of box or circle ``m`` in a brick-cache scene (None elsewhere:
    the state's level is then the file's).  Sets ``m.level0_plane``."""
    from tagcast.viewer.fine_levels import fine_levels

    fine = fine_levels(state)
    if fine is None or m.kind not in ("box", "circle"):
        return None
    m.level0_plane = plane0(state, fine, m.view, m.index)
    spacing0 = tuple(float(s) for s in np.linalg.norm(fine.affine0[:3, :3], axis=0))
    return Level0Region(fine.image_path, m, state.volume.data.shape[:3], state.volume.spacing,
                        fine, spacing0, units)
