"""A saved scene of an OME-Zarr refining to level 1 (coarse level 2) brings its full-resolution
segmentation down the pyramid once: level 1 from level 0, level 2 from level 1, the priority
counted once — it halved level 0 twice and counted it twice (7 of 27 CPU s opening a 1 GB
CT's scene) — with the labels of each level voxel for voxel as before."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.io import load_labels  # noqa: E402
from tagcast.model import labels as labels_mod, pyramid  # noqa: E402
from tagcast.model.pyramid import label_priority  # noqa: E402
from tagcast.scene_file import open_scene_file  # noqa: E402

from tests.viewer.test_scene_zarr import LEVEL1, scene  # noqa: E402,F401
from tests.viewer.test_refine_viewer import _budget_mb  # noqa: E402


def test_the_levels_are_made_each_from_the_finer_one(scene, monkeypatch):  # noqa: F811
    path = scene[0]
    halvings, counted = [], []
    real_down, real_counts = pyramid.downsample_labels, labels_mod.LabelVolume.counts

    depth = []

    def down(ids, rank, **k):      # outer calls only (a Fortran-order array recurses once)
        if not depth:
            halvings.append(np.asarray(ids).shape)
        depth.append(1)
        try:
            return real_down(ids, rank, **k)
        finally:
            depth.pop()

    def counts(self):
        counted.append(self.ids.shape)
        return real_counts(self)

    monkeypatch.setattr(pyramid, "downsample_labels", down)
    monkeypatch.setattr(labels_mod.LabelVolume, "counts", counts)
    opened, _ = open_scene_file(path, budget_mb=_budget_mb(int(np.prod(LEVEL1)), 1.5),
                                quick_voxels=20_000)
    plan = opened.refinement.plan
    assert (plan.coarse, plan.target) == (2, 1)
    full = load_labels(str(path.with_name("s.seg.nrrd")))
    assert halvings == [full.ids.shape, LEVEL1]          # level 0 halved once
    # and counted at most once (none: the read's histogram gives the counts,
    # tests/viewer/test_scene_open_counts_once.py)
    assert counted in ([], [full.ids.shape])
    rank = label_priority(real_counts(full))
    level1 = real_down(full.ids, rank)
    np.testing.assert_array_equal(_target(opened.refinement).ids, level1)
    np.testing.assert_array_equal(opened.labels.ids, real_down(level1, rank))
    assert opened.labels.metadata["zarr_level"] == 2


def _target(refinement):
    """The refinement's in-memory target labels (its refine.ArrayLevel)."""
    reader = next(v for v in vars(refinement).values() if type(v).__name__ == "ArrayLevel")
    return reader.labels
