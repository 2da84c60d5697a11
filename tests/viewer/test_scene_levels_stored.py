"""Reopening a saved scene of an OME-Zarr with its full-resolution segmentation does not read the
segmentation again: the first open keeps the label levels it made (the refinement's target
and the coarse level shown) in the pyramid cache, keyed by the segmentation's SHA-256 and file
identity (tagcast.scene_levels); the next open shows them — the same IDs, values, grid and
metadata — without decoding a voxel of the ``.seg.nrrd``.  A scene saved again with other
labels, or a damaged stored level, is never shown from the cache: its levels are made from the
file.  Counted (decodes of the file), never timed."""

from __future__ import annotations

import json
import os
import shutil

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.io import seg_nrrd  # noqa: E402
from tagcast.scene_file import open_scene_file  # noqa: E402
from tagcast.scene_levels import _encode  # noqa: E402

from tests.viewer.test_scene_zarr import LEVEL1, scene  # noqa: E402,F401
from tests.viewer.test_refine_viewer import _budget_mb  # noqa: E402

BUDGET = _budget_mb(int(np.prod(LEVEL1)), 1.5)     # refines to level 1, level 2 shown first


@pytest.fixture
def folder(scene, tmp_path, monkeypatch):  # noqa: F811
    """A copy of the scene whose segmentation is not a file being written (cacheable), with an
    empty pyramid cache of its own; decodes of a .seg.nrrd counted in ``decodes``."""
    shutil.copytree(scene[0].parent, tmp_path / "s")
    _age(tmp_path / "s" / "s.seg.nrrd")
    monkeypatch.setenv("TAGCAST_PYRAMID_CACHE", str(tmp_path / "cache"))
    decodes = []
    real = seg_nrrd.read_voxels

    def counted(*a, **k):
        decodes.append(a[0])
        return real(*a, **k)

    monkeypatch.setattr(seg_nrrd, "read_voxels", counted)
    return tmp_path / "s" / scene[0].name, decodes


def _age(path) -> None:
    old = os.stat(path).st_mtime - 3600
    os.utime(path, (old, old))


def _open(path):
    opened, _ = open_scene_file(path, budget_mb=BUDGET, quick_voxels=20_000)
    assert (opened.refinement.plan.coarse, opened.refinement.plan.target) == (2, 1)
    return opened


def _target(opened):
    return opened.refinement.label_reader.labels


def _same_labels(a, b) -> None:
    np.testing.assert_array_equal(np.asarray(a.ids), np.asarray(b.ids))
    assert a.ids.dtype == b.ids.dtype
    np.testing.assert_array_equal(a.values, b.values)
    np.testing.assert_array_equal(a.affine, b.affine)
    assert a.spacing == b.spacing and a.path == b.path
    assert json.dumps(_encode(a.metadata), sort_keys=True) == json.dumps(_encode(b.metadata),
                                                                         sort_keys=True)


def test_a_reopen_shows_the_stored_levels_without_decoding_the_segmentation(folder):
    path, decodes = folder
    first = _open(path)
    assert len(decodes) == 1                         # the first open decodes the file once
    again = _open(path)
    assert len(decodes) == 1                         # the reopen: not at all
    _same_labels(again.labels, first.labels)         # level 2, shown first
    _same_labels(_target(again), _target(first))     # level 1, the refinement's target
    assert again.labels.metadata["zarr_level"] == 2 and _target(again).metadata["zarr_level"] == 1
    again.labels.ids[0, 0, 0] = 9                    # an edit stays in memory (copy-on-write)
    assert _open(path).labels.ids[0, 0, 0] == first.labels.ids[0, 0, 0]


def test_a_scene_saved_again_with_other_labels_is_never_shown_from_the_cache(folder):
    from tagcast.io import load_volume
    from tagcast.model.labels import labels_from_array
    from tagcast.scene_file import read_scene, write_scene

    path, decodes = folder
    first = _open(path)
    scene = read_scene(path)
    vol = load_volume(str(scene.image))
    lab = np.zeros(vol.data.shape, np.uint8)
    lab[10:40, 10:40, 10:40] = 4                     # another segmentation, one cube
    write_scene(path, volume=vol, labels=labels_from_array(lab, affine=vol.affine,
                                                           spacing=vol.spacing),
                lut=scene.lut, force=True)
    _age(path.with_name("s.seg.nrrd"))
    n = len(decodes)
    again = _open(path)
    assert len(decodes) == n + 1                     # read from the new file
    assert set(np.unique(again.labels.values)) == {0, 4}
    assert not np.array_equal(np.asarray(again.labels.ids), np.asarray(first.labels.ids))


def test_a_damaged_stored_level_is_made_again_from_the_file(folder, capsys):
    path, decodes = folder
    first = _open(path)
    cache = path.parent.parent / "cache"
    level = next(cache.rglob("level1.npy"))
    data = np.load(level)
    data[data == 0] = 1                              # same shape and dtype, other IDs
    with open(level, "wb") as fh:
        np.lib.format.write_array(fh, data)
    again = _open(path)
    assert len(decodes) == 2                         # not served: the file read again
    _same_labels(_target(again), _target(first))
    assert "not what was stored" in capsys.readouterr().err


def test_without_a_recorded_hash_nothing_is_served_from_the_cache(folder):
    path, decodes = folder
    info = json.loads(path.read_text())
    info.pop("segmentation_sha256")                   # a scene saved before hashes were
    path.write_text(json.dumps(info))
    _open(path)
    _open(path)
    assert len(decodes) == 2
