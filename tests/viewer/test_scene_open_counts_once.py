"""Opening a saved scene of an OME-Zarr with its full-resolution segmentation counts the label
map once: the read's value histogram (what compaction needs) gives the voxels per object that
the pyramid's priority needs — it was counted again by ``labels.counts()`` (one more pass over
the whole map, ~1 s of a 1 GB CT's open).  Opened again, the map is not counted at all (the
levels the first open kept are shown: tagcast.scene_levels).  The levels shown are voxel for
voxel those of the counted rank."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.io import load_labels  # noqa: E402
from tagcast.model import labels as labels_mod, pyramid  # noqa: E402
from tagcast.model.labels import remember_read_counts, take_read_counts  # noqa: E402
from tagcast.model.pyramid import label_priority  # noqa: E402
from tagcast.scene_file import open_scene_file  # noqa: E402

from tests.viewer.test_scene_zarr import LEVEL1, scene  # noqa: E402,F401
from tests.viewer.test_refine_viewer import _budget_mb  # noqa: E402


def _counted_voxels(monkeypatch) -> list:
    """Voxels each pass of the counting kernel went over (summed per call of the kernel)."""
    seen = []
    real = labels_mod._histogram

    def histogram(flat, hits):
        seen.append(int(flat.size))
        return real(flat, hits)

    monkeypatch.setattr(labels_mod, "_histogram", histogram)
    return seen


def test_the_label_map_is_counted_once_then_not_at_all(scene, monkeypatch, tmp_path):  # noqa: F811
    import os
    import shutil

    shutil.copytree(scene[0].parent, tmp_path / "s")
    path = tmp_path / "s" / scene[0].name
    old = os.stat(path.with_name("s.seg.nrrd")).st_mtime - 3600   # not a file being written: cached
    os.utime(path.with_name("s.seg.nrrd"), (old, old))
    monkeypatch.setenv("TAGCAST_PYRAMID_CACHE", str(tmp_path / "cache"))   # nothing cached yet
    seen = _counted_voxels(monkeypatch)
    budget = _budget_mb(int(np.prod(LEVEL1)), 1.5)
    opened, _ = open_scene_file(path, budget_mb=budget, quick_voxels=20_000)
    assert (opened.refinement.plan.coarse, opened.refinement.plan.target) == (2, 1)
    full = load_labels(str(path.with_name("s.seg.nrrd")))
    assert sum(seen) == full.ids.size            # one pass (it was two: 2 × the map)
    rank = label_priority(full.counts())
    level1 = pyramid.downsample_labels(full.ids, rank)
    np.testing.assert_array_equal(opened.labels.ids, pyramid.downsample_labels(level1, rank))
    del seen[:]
    again, _ = open_scene_file(path, budget_mb=budget, quick_voxels=20_000)
    assert sum(seen) == 0                        # the stored levels: no pass at all
    np.testing.assert_array_equal(again.labels.ids, opened.labels.ids)


def test_read_counts_are_taken_once_and_never_for_other_ids():
    ids = np.array([[0, 1], [1, 2]], np.uint8)
    lab = labels_mod.LabelVolume(ids=ids, values=np.array([0, 4, 9]), affine=np.eye(4),
                                 spacing=(1.0, 1.0))
    remember_read_counts(lab, np.array([1, 2, 1]))
    assert take_read_counts(lab).tolist() == [1, 2, 1]
    assert take_read_counts(lab) is None                     # taken: an edit may follow
    remember_read_counts(lab, np.array([1, 2, 1]))
    lab.ids = ids.astype(np.uint16)                          # other IDs since the read
    assert take_read_counts(lab) is None
