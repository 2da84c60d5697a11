"""The status line after opening labels and after saving them (WALK, session 3): opening labels
from the File tab left the volume's "opened ct.nii.gz" standing; saving named objects to a
.nii.gz said "saved organs.nii.gz" and the names were gone on reopening ("label 5") — the line
now says so and points to .seg.nrrd."""

from __future__ import annotations

import numpy as np
import pytest
from tagcast.model.state import ViewerState
from tagcast.viewer.actions import files
from tagcast.viewer.actions import lut as lut_actions

from tests.viewer.opening import open_file


@pytest.fixture
def opened(tmp_path, monkeypatch):
    import nibabel as nib

    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    data = np.full((20, 18, 12), -800, np.int16)
    data[4:12, 4:12, 3:9] = 60
    lab = np.zeros(data.shape, np.uint8)
    lab[4:12, 4:12, 3:9] = 5
    lab[14:17, 3:6, 2:4] = 1
    nib.save(nib.Nifti1Image(data, np.eye(4)), str(tmp_path / "ct.nii.gz"))
    nib.save(nib.Nifti1Image(lab, np.eye(4)), str(tmp_path / "seg.nii.gz"))
    st = ViewerState()
    open_file(st, tmp_path / "ct.nii.gz", "volume")
    open_file(st, tmp_path / "seg.nii.gz", "labels")
    return st, tmp_path


def test_opening_labels_says_so(opened):
    st, _ = opened
    assert st.status == "opened seg.nii.gz: 2 objects"


def test_saving_named_objects_as_nifti_says_the_names_are_not_kept(opened):
    st, tmp = opened
    lut_actions.rename(st, 5, "liver", merge=False)
    files.save_labels_file(st, tmp / "organs.nii.gz")
    assert st.status.startswith("saved organs.nii.gz (values only: the names of 1 object are not")
    assert st.status.endswith("save as .seg.nrrd to keep names and colours)")
    files.save_labels_file(st, tmp / "organs.seg.nrrd")
    assert st.status == "saved organs.seg.nrrd"
    back = ViewerState()
    open_file(back, tmp / "ct.nii.gz", "volume")
    open_file(back, tmp / "organs.nii.gz", "labels")
    assert back.entry(5).name == "label 5"        # what the note warned of


def test_unnamed_objects_save_as_nifti_without_a_note(opened):
    st, tmp = opened
    files.save_labels_file(st, tmp / "plain.nii.gz")
    assert st.status == "saved plain.nii.gz"


def test_a_scan_opened_as_labels_is_refused_in_one_line(tmp_path, monkeypatch):
    """The File tab's labels field given the CT itself: it opened as 1710 'objects' (the
    commands' --labels refused it already)."""
    import nibabel as nib
    from tagcast.errors import TagcastError

    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    ct = np.random.default_rng(0).integers(-1000, 1000, size=(20, 18, 12)).astype(np.int16)
    nib.save(nib.Nifti1Image(ct, np.eye(4)), str(tmp_path / "ct.nii.gz"))
    st = ViewerState()
    open_file(st, tmp_path / "ct.nii.gz", "volume")
    with pytest.raises(TagcastError) as err:
        open_file(st, tmp_path / "ct.nii.gz", "labels")
    line = str(err.value)
    assert "\n" not in line and "looks like an image, not labels" in line and "ct.nii.gz" in line
    assert "open it as the volume" in line
    assert st.labels is None                          # the scene stays as it was
