"""`tagcast view NAME.tagcast.json`: a saved scene opens (headless with --frames); a scene that is
not JSON, of another version, whose image is gone or is another image now, is one line
`tagcast: error: …` and exit 2."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from tests.conftest import REPO
from tests.waiting import HANG_S


def _tagcast(*args):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    return subprocess.run([sys.executable, "-m", "tagcast", *args], cwd=REPO, capture_output=True,
                          text=True, timeout=HANG_S, env=env)


def _nifti(path, data, zooms=(1.5, 1.5, 2.0)):
    import nibabel as nib

    nib.save(nib.Nifti1Image(data, np.diag([*zooms, 1.0])), str(path))


@pytest.fixture
def scene(tmp_path):
    """A 24³ image with two objects and seeds (one of them background), saved as a scene."""
    from tagcast.io import load_volume
    from tagcast.model.labels import labels_from_array
    from tagcast.model.lut import LookupTable
    from tagcast.scene_file import write_scene

    (tmp_path / "img").mkdir()
    img = np.random.default_rng(0).normal(100, 10, (24, 24, 24)).astype(np.int16)
    _nifti(tmp_path / "img" / "ct.nii.gz", img)
    vol = load_volume(str(tmp_path / "img" / "ct.nii.gz"))
    lab = np.zeros((24, 24, 24), np.int16)
    lab[2:8, 2:8, 2:8], lab[12:20, 12:20, 12:20] = 3, 7
    labels = labels_from_array(lab, affine=vol.affine, spacing=vol.spacing)
    seeds = np.zeros(lab.shape, np.int32)
    seeds[4, 4, 4], seeds[15, 15, 15], seeds[22, 1, 1] = 3, 7, -1
    lut = LookupTable.for_values([3, 7], {3: "cyst", 7: "kidney"})
    lut.update(3, visible=False)
    path = write_scene(tmp_path / "s.tagcast.json", volume=vol, labels=labels, lut=lut, seeds=seeds)
    return tmp_path, path, lab, seeds


def test_a_scene_reads_back_its_labels_seeds_and_lut(scene):
    from tagcast.scene_file import open_scene_file

    tmp, path, lab, seeds = scene
    info = json.loads(path.read_text())
    assert info["image"] == os.path.join("img", "ct.nii.gz") and info["focus"] == [7]
    opened, sf = open_scene_file(path)
    np.testing.assert_array_equal(opened.labels.original(), lab)
    np.testing.assert_array_equal(opened.labels.metadata["seeds"], seeds)
    assert (sf.lut.entries[3].name, sf.lut.entries[3].visible) == ("cyst", False)


def test_view_opens_a_scene_headless(scene, tmp_path):
    _, path, _, _ = scene
    stats = tmp_path / "stats.json"
    res = _tagcast("view", str(path), "--frames", "1", "--size", "320x240", "--stats", str(stats))
    assert res.returncode == 0, res.stderr
    assert json.loads(stats.read_text())["frames"] == 1


def _refused(path, *extra):
    res = _tagcast("view", str(path), "--frames", "1", *extra)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"tagcast: error: {path}: "), res.stderr
    return lines[0]


def test_a_scene_that_is_not_json_is_one_line(scene):
    _, path, _, _ = scene
    path.write_text("{\"format\": \"tagcast-scene\",")
    assert "is not a tagcast scene: not JSON" in _refused(path)


def test_a_scene_of_another_version_is_one_line(scene):
    _, path, _, _ = scene
    path.write_text(json.dumps({**json.loads(path.read_text()), "version": 2}))
    assert "version 2; this tagcast reads version 1: update tagcast" in _refused(path)


def test_a_scene_whose_image_moved_is_one_line(scene):
    tmp, path, _, _ = scene
    os.rename(tmp / "img", tmp / "elsewhere")
    line = _refused(path)
    assert "the scene's image img/ct.nii.gz is not found" in line and "put the image back" in line


def test_a_scene_moved_without_its_image_finds_it_by_the_absolute_path(scene):
    from tagcast.scene_file import read_scene

    tmp, path, _, _ = scene
    (tmp / "moved").mkdir()
    for name in ("s.tagcast.json", "s.seg.nrrd"):
        os.rename(tmp / name, tmp / "moved" / name)
    assert read_scene(tmp / "moved" / "s.tagcast.json").image == tmp / "img" / "ct.nii.gz"


def test_a_scene_whose_image_is_another_grid_is_one_line(scene):
    tmp, path, _, _ = scene
    _nifti(tmp / "img" / "ct.nii.gz", np.zeros((20, 24, 24), np.int16))
    line = _refused(path)
    assert "has the grid 20×24×24 at 1.5×1.5×2 mm, but the scene was saved on 24×24×24" in line


def test_a_scene_whose_image_has_another_spacing_is_one_line(scene):
    """The same shape at 2 mm voxels (saved at 1.5×1.5×2) is another image too (the manifest keeps the spacing)."""
    tmp, path, _, _ = scene
    _nifti(tmp / "img" / "ct.nii.gz", np.zeros((24, 24, 24), np.int16), zooms=(2.0, 2.0, 2.0))
    line = _refused(path)
    assert "has the grid 24×24×24 at 2×2×2 mm, but the scene was saved on 24×24×24 at 1.5×1.5×2 mm" in line


def test_a_scene_without_its_segmentation_is_one_line(scene):
    tmp, path, _, _ = scene
    os.remove(tmp / "s.seg.nrrd")
    assert "segmentation s.seg.nrrd is not beside the manifest" in _refused(path)


def test_a_scene_with_labels_is_refused(scene):
    tmp, path, _, _ = scene
    assert "either the scene or --labels" in _refused(path, "--labels", str(tmp / "s.seg.nrrd"))


def test_the_focus_set_is_kept_over_another_lut(scene):
    from tagcast.model.lut import LookupTable
    from tagcast.model.state import ViewerState
    from tagcast.scene_file import open_scene_file
    from tagcast.viewer.actions.scene_file import show_scene

    _, path, _, seeds = scene
    opened, sf = open_scene_file(path)
    sf.lut = LookupTable.for_values([3, 7])          # as `--lut` replaces the scene's table
    st = ViewerState()
    show_scene(st, opened, sf)
    assert [st.lut.entry(v).visible for v in (3, 7)] == [False, True]
    np.testing.assert_array_equal(st.editor.seeds, seeds)
