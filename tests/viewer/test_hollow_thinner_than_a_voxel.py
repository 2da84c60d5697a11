"""Hollow and Margin by less than a voxel say so (WALK, session 4).  Under Xvfb on the shared CT
(3 mm voxels) the Edit tab's default 2 mm Hollow said "hollow object 1 to a 2 mm shell: 59064
voxels changed" — every voxel of the object went, the 3D view showed only the CT — and a 1 mm
Margin said "nothing changed" with no word why."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
from tagcast.viewer.editor import hollow

LIVER = 5


def test_the_default_hollow_on_3_mm_voxels_is_refused_and_the_liver_stays(shared_ct_edit_ui):
    ui = shared_ct_edit_ui(value=LIVER)
    st = ui.state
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


def test_a_margin_under_one_voxel_says_it_would_change_nothing(shared_ct_edit_ui):
    """1 mm on 3 mm voxels: 'grow liver by 1 mm: nothing changed' with no word why, before."""
    from tagcast.viewer.editor import margin

    ui = shared_ct_edit_ui(value=LIVER)
    st = ui.state
    ui.click_widget("edit:tool:margin")
    margin.set_margin(st, mm=1.0)
    ui.click_widget("edit:margin_grow")
    assert "under one voxel" in (st.error or "") and "3 mm or more" in st.error
    assert not st.history.undo_stack
    ui.click_widget("error_ok")
    margin.set_margin(st, mm=3.0)
    ui.click_widget("edit:margin_shrink")
    assert st.error is None and len(st.history.undo_stack) == 1
