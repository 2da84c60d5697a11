"""Hollow and Margin by less than a voxel say so (WALK, session 4).  Under Xvfb on the shared CT
(3 mm voxels) the Edit tab's default 2 mm Hollow said "hollow object 1 to a 2 mm shell: 59064
voxels changed" — every voxel of the object went, the 3D view showed only the CT — and a 1 mm
Margin said "nothing changed" with no word why."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
from tagcast.io import load_labels, load_volume
from tagcast.model.lut_files import preset_lut
from tagcast.viewer.editor import hollow
from tagcast.viewer.editor import state as es

LIVER = 5


def test_the_default_hollow_on_3_mm_voxels_is_refused_and_the_liver_stays(make_ui, totalseg_dir):
    vol = load_volume(str(totalseg_dir / "example_ct_sm.nii.gz"))
    labels = load_labels(str(totalseg_dir / "example_seg.nii.gz"), like=vol)
    ui = make_ui((1280, 900), scene=(vol, labels, preset_lut("totalseg")), tab="Edit")
    st = ui.state
    es.set_value(st, LIVER)
    ui.click_widget("edit:tool:hollow")
    before = st.labels.original().copy()
    ui.click_widget("edit:hollow")                    # the default 2 mm shell
    assert "thinner than the voxels" in (st.error or "") and "3 mm" in st.error
    assert np.array_equal(st.labels.original(), before) and not st.history.undo_stack
    ui.click_widget("error_ok")
    hollow.set_shell(st, 3.0)                         # a 3 mm shell: one voxel thick
    ui.click_widget("edit:hollow")
    assert st.error is None and len(st.history.undo_stack) == 1
    shell = (st.labels.original() == LIVER).sum()
    assert 0 < shell < (before == LIVER).sum()


def test_a_margin_under_one_voxel_says_it_would_change_nothing(make_ui, totalseg_dir):
    """1 mm on 3 mm voxels: 'grow liver by 1 mm: nothing changed' with no word why, before."""
    from tagcast.viewer.editor import margin

    vol = load_volume(str(totalseg_dir / "example_ct_sm.nii.gz"))
    labels = load_labels(str(totalseg_dir / "example_seg.nii.gz"), like=vol)
    ui = make_ui((1280, 900), scene=(vol, labels, preset_lut("totalseg")), tab="Edit")
    st = ui.state
    es.set_value(st, LIVER)
    ui.click_widget("edit:tool:margin")
    margin.set_margin(st, mm=1.0)
    ui.click_widget("edit:margin_grow")
    assert "under one voxel" in (st.error or "") and "3 mm or more" in st.error
    assert not st.history.undo_stack
    ui.click_widget("error_ok")
    margin.set_margin(st, mm=3.0)
    ui.click_widget("edit:margin_shrink")
    assert st.error is None and len(st.history.undo_stack) == 1
