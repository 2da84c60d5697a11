"""The File tab's scene line, clicked in the headless UI: 'Save scene...' writes NAME.tagcast.json
beside NAME.seg.nrrd, and the scene typed as the volume and opened with 'Open volume' comes back
with its objects and LUT; a damaged scene is one line on screen (the error popup), the scene shown
stays."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np  # noqa: E402


def _scene_on_file(tmp_path):
    import nibabel as nib
    from tagcast.io import load_volume
    from tagcast.model.labels import labels_from_array
    from tagcast.model.lut import LookupTable

    img = np.random.default_rng(1).normal(0, 50, (32, 28, 24)).astype(np.int16)
    nib.save(nib.Nifti1Image(img, np.eye(4)), str(tmp_path / "mr.nii.gz"))
    vol = load_volume(str(tmp_path / "mr.nii.gz"))
    lab = np.zeros(img.shape, np.uint8)
    lab[4:12, 4:12, 4:12], lab[16:28, 14:24, 10:20] = 2, 9
    return vol, labels_from_array(lab, affine=vol.affine, spacing=vol.spacing), \
        LookupTable.for_values([2, 9], {2: "left", 9: "right"})


def _open_tab(ui, name="File"):
    ui.frame_ui.panel.tab = name
    ui.frame()
    ui.frame()


def test_save_scene_and_open_it_from_the_file_tab(make_ui, tmp_path):
    ui = make_ui((1100, 760), scene=_scene_on_file(tmp_path))
    st = ui.state
    st.lut.update(9, visible=False)
    _open_tab(ui)
    panel = ui.frame_ui.panel
    panel.paths["save_scene"] = str(tmp_path / "pair")
    ui.click_widget("save_scene")
    assert (tmp_path / "pair.tagcast.json").is_file() and (tmp_path / "pair.seg.nrrd").is_file()
    assert st.status == "saved scene pair.tagcast.json (2 objects, 0 seed voxels)", st.status
    labels = st.labels.original().copy()

    st.lut.update(9, visible=True)                   # changed after the save ...
    st.lut.update(2, name="renamed")
    panel.paths["volume"] = str(tmp_path / "pair.tagcast.json")
    ui.click_widget("open_volume")
    panel.tabs["File"].wait(st)
    ui.frame()
    assert st.status.startswith("opened scene pair.tagcast.json: 2 objects"), (st.status, st.error)
    np.testing.assert_array_equal(st.labels.original(), labels)   # ... and back as saved
    assert st.lut.entries[2].name == "left" and st.lut.entries[9].visible is False

    (tmp_path / "pair.tagcast.json").write_text("[1, 2")
    shown = st.volume
    ui.click_widget("open_volume")
    panel.tabs["File"].wait(st)
    ui.frame()
    ui.frame()
    assert st.volume is shown
    assert st.error is not None and "is not a tagcast scene: not JSON" in st.error
    assert "error_ok" in panel.rects                  # the one line is on screen
