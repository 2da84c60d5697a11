"""The Edit tab's statistics table in a brick-cache scene, measured on level 0 of the file.

The state of a brick-cache scene holds a coarse level (each voxel 2^L × 2^L × 2^L of the
file's), so a table measured on it is off by that level's rounding: voxel counts are of the
coarse grid, mL and surfaces are of blocky objects, and mean / SD / min / max are of voxels that
are already averages (a min and max of a level-3 CT never reach the file's).  A clinician reads
Slicer's Segment statistics as full-resolution figures, so here the label image's level 0 and
the image's level 0 are read chunk by chunk on a thread — one chunk of each in memory at a time,
the window drawing on — and every column is measured there, the same definitions as
:func:`tagcast.segmentation.editing.object_stats`:

- voxels and mL: counted per chunk;
- mean and SD (population): per-chunk count, mean and sum of squared deviations, merged
  exactly (Chan et al.'s pairwise update) — no sum of squares to lose digits;
- min and max: per chunk, then the least and greatest;
- surface (marching cubes at 0.5, unsmoothed): each chunk is read one voxel further on its high
  sides, so every cell between two voxels lies in exactly one chunk; the volume's outer faces
  are padded with background as ``surface_area`` pads an object's box.  Marching cubes decides a
  cell from its eight corners only, so the sum over chunks is the whole volume's surface.

Until it is done the table shows the coarse level's figures marked as an estimate (see
:mod:`tagcast.viewer.editor.statistics`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from tagcast.viewer.level0_job import Level0Job, chunk_boxes


class _Acc:
    """One object's running figures."""

    __slots__ = ("n", "mean", "m2", "lo", "hi", "area")

    def __init__(self):
        self.n, self.mean, self.m2 = 0, 0.0, 0.0
        self.lo, self.hi, self.area = math.inf, -math.inf, 0.0

    def add(self, n: int, mean: float, m2: float, lo: float, hi: float) -> None:
        """Merge a chunk's count, mean and sum of squared deviations (Chan et al. 1979)."""
        total = self.n + n
        delta = mean - self.mean
        self.mean += delta * n / total
        self.m2 += m2 + delta * delta * self.n * n / total
        self.n = total
        self.lo, self.hi = min(self.lo, lo), max(self.hi, hi)


def _intensities(acc: dict, lab: np.ndarray, img: np.ndarray | None) -> None:
    """Add one chunk's voxels (and intensities, when ``img``) per value to ``acc``."""
    values, inverse, counts = np.unique(lab.reshape(-1), return_inverse=True, return_counts=True)
    if img is None:
        for v, n in zip(values.tolist(), counts.tolist()):
            if v:
                acc.setdefault(v, _Acc()).add(n, 0.0, 0.0, math.nan, math.nan)
        return
    x = img.reshape(-1).astype(np.float64)
    sums = np.bincount(inverse, weights=x, minlength=len(values))
    means = sums / counts
    m2 = np.bincount(inverse, weights=(x - means[inverse]) ** 2, minlength=len(values))
    order = np.argsort(inverse, kind="stable")
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    lo = np.minimum.reduceat(x[order], starts)
    hi = np.maximum.reduceat(x[order], starts)
    for i, v in enumerate(values.tolist()):
        if v:
            acc.setdefault(v, _Acc()).add(int(counts[i]), float(means[i]), float(m2[i]),
                                          float(lo[i]), float(hi[i]))


def _surfaces(acc: dict, ext: np.ndarray, pads, spacing) -> None:
    """Add the marching-cubes area of each object's cells in one chunk read one voxel further
    (``ext``); ``pads``: ((low, high) per axis) of background where the chunk meets the
    volume's faces."""
    from skimage import measure

    for v in np.unique(ext).tolist():
        if not v:
            continue
        mask = np.pad(ext == v, pads).astype(np.float32)
        if mask.min() == mask.max() or min(mask.shape) < 2:   # no crossing: no surface here
            continue
        verts, faces, _, _ = measure.marching_cubes(mask, 0.5, spacing=tuple(spacing))
        acc.setdefault(v, _Acc()).area += float(measure.mesh_surface_area(verts, faces))


def measure_level0(labels_path, image_path=None, *, values=(), spacing, progress=None,
                   surface: bool = True) -> list:
    """:class:`~tagcast.segmentation.editing.ObjectStats` rows of every object of the label
    image's level 0 (with the image's level 0 for the intensities, when ``image_path``), one
    per value of ``values`` too where it has no voxel (0 voxels, NaN intensities); ascending
    value.  ``spacing``: level 0's voxel size in mm.  ``progress(fraction)`` after each chunk."""
    from tagcast.io.zarr_io import LevelReader
    from tagcast.segmentation.editing import ObjectStats

    labels = LevelReader(labels_path, level=0)
    image = None if image_path is None else LevelReader(image_path, level=0)
    shape = tuple(int(n) for n in labels.shape)
    boxes = list(chunk_boxes(shape, labels.chunks))
    acc: dict = {}
    for done, box in enumerate(boxes, start=1):
        ext = tuple(slice(b.start, min(b.stop + 1, n)) for b, n in zip(box, shape))
        lab_ext = np.asarray(labels.read(ext))
        inner = tuple(slice(0, b.stop - b.start) for b in box)
        lab = lab_ext[inner]
        _intensities(acc, lab, None if image is None else np.asarray(image.read(box)))
        if surface:
            pads = tuple((1 if b.start == 0 else 0, 1 if b.stop >= n else 0)
                         for b, n in zip(box, shape))
            _surfaces(acc, lab_ext, pads, spacing)
        if progress is not None:
            progress(done / len(boxes))
    voxel_ml = math.prod(spacing) / 1000.0
    rows = []
    for v in sorted(set(acc) | {int(x) for x in values if int(x)}):
        a = acc.get(v, _Acc())
        if a.n and image is not None:
            stats = (a.mean, math.sqrt(a.m2 / a.n), a.lo, a.hi)
        else:
            stats = (math.nan,) * 4
        area = (a.area if a.n else 0.0) if surface else math.nan
        rows.append(ObjectStats(int(v), int(a.n), float(a.n * voxel_ml), *stats, area))
    return rows


class Level0Stats(Level0Job):
    """:func:`measure_level0` on its own thread (:class:`~tagcast.viewer.level0_job.Level0Job`):
    ``rows`` once done (None before), ``fraction``, ``error``; ``key`` says what it measures
    (the label image, its level-0 version, the image)."""

    thread_name = "tagcast-level0-stats"

    def __init__(self, labels_path, image_path, *, values, spacing, key=None):
        super().__init__()
        self.labels_path = Path(labels_path)
        self.image_path = None if image_path is None else Path(image_path)
        self.values, self.spacing, self.key = tuple(values), tuple(spacing), key
        self._start()

    def measure(self, progress) -> list:
        return measure_level0(self.labels_path, self.image_path, values=self.values,
                              spacing=self.spacing, progress=progress)

    @property
    def rows(self) -> list | None:
        return self.result


def start_for(state):
    """A :class:`Level0Stats` of the brick-cache scene's label image and image, or None when
    the state is not a brick-cache scene with a label image (its own level is then the file's)."""
    from tagcast.model.labels import unused
    from tagcast.viewer.fine_levels import fine_levels
    from tagcast.viewer.level0_volumes import version

    fine = fine_levels(state)
    if fine is None or fine.labels_path is None:
        return None
    spacing = np.linalg.norm(fine.affine0[:3, :3], axis=0)
    gone = set(unused(state.labels)) if state.labels is not None else set()
    values = [int(v) for v in (state.labels.values if state.labels is not None else ())
              if int(v) and int(v) not in gone]
    has_image = state.volume is not None and state.volume.data.ndim == 3
    return Level0Stats(fine.labels_path, fine.image_path if has_image else None, values=values,
                       spacing=tuple(float(s) for s in spacing),
                       key=(str(fine.labels_path), version(fine.labels_path)))
