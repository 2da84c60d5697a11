"""Names and colours a label file carries reach the panel's table (and `tagcast info`) without a
LUT file; an explicit LUT still wins.  One mechanism: ``LabelVolume.metadata["lut"]`` read by
``LookupTable.for_labels``."""

from __future__ import annotations

import json

import nibabel as nib
import numpy as np
from tagcast.cli.main import main
from tagcast.io import load_labels, load_volume, write_labels
from tagcast.model.labels import labels_from_array
from tagcast.model.lut import LookupTable, LutEntry
from tagcast.model.state import ViewerState
from tagcast.viewer.actions import files
from tagcast.viewer.actions import scene as scene_actions

from tests.viewer.opening import open_file

AFFINE = np.diag([0.8, 0.8, 2.0, 1.0])


def _scene(tmp_path):
    ct = np.zeros((10, 9, 6), np.int16)
    ct[2:6, 2:6, 1:4] = 60
    nib.save(nib.Nifti1Image(ct, AFFINE), str(tmp_path / "ct.nii.gz"))
    arr = np.zeros(ct.shape, np.uint8)
    arr[2:6, 2:6, 1:4] = 5
    arr[7:9, 1:3, 0:2] = 9
    lut = LookupTable()
    lut.entries[5] = LutEntry(5, "liver", (0.9, 0.4, 0.1, 1.0))
    labels = labels_from_array(arr, affine=AFFINE, spacing=(0.8, 0.8, 2.0))
    seg = write_labels(labels, tmp_path / "organs.seg.nrrd", lut=lut)
    return tmp_path / "ct.nii.gz", seg


def test_opening_a_seg_nrrd_fills_the_table_with_its_names_and_colours(tmp_path):
    ct, seg = _scene(tmp_path)
    state = ViewerState()
    open_file(state, ct, "volume")
    open_file(state, seg, "labels")
    assert state.lut.entry(5).name == "liver"
    assert state.lut.entry(5).rgba == (0.9, 0.4, 0.1, 1.0)
    assert state.lut.entry(9).name == "label 9"   # the writer's name for an unnamed value
    # the same when both come in at once (tagcast view CT --labels SEG) → load_scene
    state2 = ViewerState()
    vol = load_volume(str(ct))
    scene_actions.load_scene(state2, vol, load_labels(str(seg), like=vol))
    assert state2.lut.entry(5).name == "liver"


def test_an_explicit_lut_still_wins(tmp_path):
    ct, seg = _scene(tmp_path)
    mine = LookupTable()
    mine.entries[5] = LutEntry(5, "hepar", (0.1, 0.2, 0.3, 1.0))
    state = ViewerState()
    vol = load_volume(ct)
    scene_actions.load_scene(state, vol, load_labels(seg, like=vol), mine)
    assert state.lut.entry(5).name == "hepar" and state.lut.entry(5).rgba == (0.1, 0.2, 0.3, 1.0)


def test_for_labels_completes_the_files_table_and_leaves_it_untouched(tmp_path):
    _, seg = _scene(tmp_path)
    labels = load_labels(seg)
    labels.metadata["lut"].entries.pop(9)
    lut = LookupTable.for_labels(labels)
    assert sorted(lut.entries) == [5, 9] and lut.entry(9).name == "label 9"
    assert sorted(labels.metadata["lut"].entries) == [5]      # a copy: the file's table stays
    plain = labels_from_array(np.array([[[0, 3]]]), affine=np.eye(4), spacing=(1, 1, 1))
    assert LookupTable.for_labels(plain).entry(3).name == "label 3"


def test_info_lists_the_names_from_the_file(tmp_path, capsys):
    ct, seg = _scene(tmp_path)
    assert main(["info", str(seg), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["kind"] == "labels" and report["label_names"]["5"] == "liver"
    assert main(["info", str(seg), "--like", str(ct), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["label_names"]["5"] == "liver"


def test_saving_from_the_viewer_writes_the_tables_names_into_a_seg_nrrd(tmp_path):
    import slicerio

    ct, seg = _scene(tmp_path)
    state = ViewerState()
    open_file(state, ct, "volume")
    open_file(state, seg, "labels")
    state.lut.update(9, name="gallbladder", rgba=(0.2, 0.7, 0.3, 1.0))   # an edit in the panel
    out = tmp_path / "edited.seg.nrrd"
    files.save_labels_file(state, out)
    segments = {s["labelValue"]: s for s in slicerio.read_segmentation(str(out))["segments"]}
    assert segments[9]["name"] == "gallbladder" and segments[9]["color"] == [0.2, 0.7, 0.3]
    assert segments[5]["name"] == "liver"


def test_render_draws_the_seg_nrrd_colours_and_an_explicit_lut_wins(tmp_path, capsys):
    """`tagcast render` (headless EGL) paints the object in the colour the .seg.nrrd gives it."""
    from PIL import Image

    n = 24
    x, y, z = np.mgrid[:n, :n, :n]
    ball = (x - 12) ** 2 + (y - 12) ** 2 + (z - 12) ** 2 < 64
    nib.save(nib.Nifti1Image(ball.astype(np.float32) * 100, np.eye(4)), str(tmp_path / "v.nii.gz"))
    lut = LookupTable()
    lut.entries[3] = LutEntry(3, "tumour", (0.0, 1.0, 0.0, 1.0))     # pure green
    labels = labels_from_array(ball.astype(np.uint8) * 3, affine=np.eye(4), spacing=(1, 1, 1))
    seg = write_labels(labels, tmp_path / "ball.seg.nrrd", lut=lut)
    other = LookupTable()
    other.entries[3] = LutEntry(3, "tumour", (1.0, 0.0, 0.0, 1.0))   # pure red
    from tagcast.model.lut_files import save_lut

    red = save_lut(other, tmp_path / "red.json")

    def centre_rgb(extra, name):
        out = tmp_path / name
        args = ["render", str(tmp_path / "v.nii.gz"), "--labels", str(seg), "--shading", "off",
                "--size", "32x32", "-o", str(out), *extra]
        assert main(args) == 0, capsys.readouterr().err
        return np.asarray(Image.open(out).convert("RGB"))[16, 16].astype(int)

    r, g, b = centre_rgb([], "file.png")
    assert g > 100 and r < 30 and b < 30
    r, g, b = centre_rgb(["--lut", str(red)], "lut.png")
    assert r > 100 and g < 30 and b < 30


def test_dropping_a_cropped_seg_nrrd_opens_it_as_labels_on_the_volume(tmp_path):
    """Slicer may save a segmentation cropped to its segments: a drop still means labels."""
    import nrrd

    ct, _ = _scene(tmp_path)
    crop = np.zeros((3, 3, 2), np.uint8)
    crop[1, 1, :] = 1
    lps = np.diag([-1.0, -1.0, 1.0, 1.0]) @ AFFINE
    origin = lps[:3, 3] + lps[:3, :3] @ [4, 3, 2]
    header = {"space": "left-posterior-superior", "space directions": lps[:3, :3].T,
              "space origin": origin, "kinds": ["domain"] * 3, "Segment0_ID": "s1",
              "Segment0_Name": "nodule", "Segment0_Color": "0.1 0.9 0.1", "Segment0_LabelValue": "1",
              "Segment0_Layer": "0", "Segment0_Extent": "1 1 1 1 0 1",
              "Segmentation_ReferenceImageExtentOffset": "4 3 2"}
    path = tmp_path / "nodule.seg.nrrd"
    nrrd.write(str(path), crop, header, index_order="F")
    state = ViewerState()
    open_file(state, ct, "volume")
    open_file(state, path)
    assert state.volume.path.endswith("ct.nii.gz")             # the scene stays
    assert state.lut.entry(1).name == "nodule"
    assert np.argwhere(state.labels.original() == 1).tolist() == [[5, 4, 2], [5, 4, 3]]
