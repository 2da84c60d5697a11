"""The Objects tab's mL in a brick-cache scene, counted on level 0 of the file.

The state of a brick-cache scene holds a coarse level (level 3 of a 4 GB CT: each voxel 8×8×8
of the file's), so volumes measured on it are off by that level's rounding (the shared CT's
liver 1121 mL at level 1 against 1043 mL in the file; a one-slice object ~13× its volume).  A
clinician reads these figures, so the label image's level 0 is counted — chunk by chunk, on a
thread, the window drawing on — and the table shows the coarse level's figure marked as an
estimate (``~``, and ``(mL on level 3: an estimate; counting level 0: 40 %)`` under it) until
the count is done (``(mL counted on level 0)``).  A count is kept per label-image version (the
level-0 folder's file count, bytes and newest time), so reopening the scene after a write-back
recounts, and reopening it unchanged does not.
"""

from __future__ import annotations

import os
import threading
from pathlib import Path

import numpy as np

from tagcast.viewer.level0_job import Level0Job, chunk_boxes

_CACHE: dict = {}            # (real path, version) → {file label value: level-0 voxels}
_CACHE_LOCK = threading.Lock()


def version(labels_path) -> tuple:
    """The label image's level-0 version: (files, bytes, newest mtime_ns) of its level-0 folder."""
    from tagcast.io.zarr_io import open_image

    level0 = open_image(labels_path)[1]["levels"][0]["path"]
    folder = Path(labels_path) / level0 if level0 else Path(labels_path)
    files = size = newest = 0
    for d, _, names in os.walk(folder):
        for n in names:
            try:
                s = os.stat(os.path.join(d, n))
            except OSError:
                continue
            files, size, newest = files + 1, size + s.st_size, max(newest, s.st_mtime_ns)
    return files, size, newest


def count_level0(labels_path, progress=None) -> dict:
    """{file label value: voxels} of the label image's level 0, read chunk by chunk (one chunk's
    voxels in memory at a time); ``progress(fraction)`` after each."""
    from tagcast.io.zarr_edit import value_counts
    from tagcast.io.zarr_io import LevelReader

    reader = LevelReader(labels_path, level=0)
    boxes = list(chunk_boxes(reader.shape, reader.chunks))
    counts: dict = {}
    for done, box in enumerate(boxes, start=1):
        for v, k in value_counts(reader.read(box, contiguous=False)).items():
            counts[v] = counts.get(v, 0) + k
        if progress is not None:
            progress(done / len(boxes))
    return counts


class Level0Count(Level0Job):
    """A level-0 count of one label image on its own thread
    (:class:`~tagcast.viewer.level0_job.Level0Job`): ``counts`` once done (None before),
    ``fraction``, ``error``.  A count already made of the same version is taken at once."""

    thread_name = "tagcast-level0-count"

    def __init__(self, labels_path):
        super().__init__()
        self.labels_path = Path(labels_path)
        self._start()

    def measure(self, progress) -> dict:
        key = (os.path.realpath(self.labels_path), version(self.labels_path))
        with _CACHE_LOCK:
            known = _CACHE.get(key)
        if known is None:
            known = count_level0(self.labels_path, progress=progress)
            with _CACHE_LOCK:
                _CACHE[key] = known
        return known

    @property
    def counts(self) -> dict | None:
        return self.result


def count_for(state) -> Level0Count | None:
    """The level-0 count of the brick-cache scene's label image (started on first asking), or
    None when the state is not a brick-cache scene with a label image."""
    from tagcast.viewer.fine_levels import fine_levels

    fine = fine_levels(state)
    if fine is None or fine.labels_path is None:
        return None
    job = getattr(fine, "level0_count", None)
    if job is None:
        job = fine.level0_count = Level0Count(fine.labels_path)
    return job


def voxel_ml(state) -> float:
    """One level-0 voxel's volume in mL."""
    from tagcast.viewer.fine_levels import fine_levels

    return float(abs(np.linalg.det(fine_levels(state).affine0[:3, :3]))) / 1000.0


def shown(state, stats) -> tuple[np.ndarray, np.ndarray, str, bool]:
    """What the Objects table shows per compact label ID: ``(mL, voxels, note, exact)`` — the
    level-0 count's in a brick-cache scene once counted (``exact``), else ``stats``' (the
    state's level) with the note saying it is an estimate; ``note`` goes under the table."""
    from tagcast.viewer.fine_levels import fine_levels

    fine = fine_levels(state)
    if fine is None:
        return stats.ml, stats.counts, "", True
    job = count_for(state)
    if job is None:                          # no label image: nothing of level 0 to count
        return stats.ml, stats.counts, f" (mL on level {fine.level})", False
    if job.counts is None:
        if job.error:
            why = f"level 0 could not be counted: {job.error}"
        else:
            why = f"counting level 0: {100 * job.fraction:.0f} %"
        return stats.ml, stats.counts, f" (mL on level {fine.level}: an estimate; {why})", False
    values = np.asarray(state.labels.values)
    voxels = np.array([job.counts.get(int(v), 0) for v in values], np.int64)
    return voxels * voxel_ml(state), voxels, " (mL counted on level 0)", True
