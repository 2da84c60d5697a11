"""Hollow and Margin by less than a voxel say so (WALK, session 4) — before the button is pressed
(WALK2, this session).  Under Xvfb on the shared CT (3 mm voxels) the Edit tab's default 2 mm
Hollow said "hollow object 1 to a 2 mm shell: 59064 voxels changed" — every voxel of the object
went — and a 1 mm Margin said "nothing changed" with no word why; then both were refused only
as an error popup after the press, and the default shell itself was refused.  Now the default
shell follows the voxels (3 mm there), and a size under a voxel greys the button out with the
reason beside it."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
from tagcast.viewer.editor import hollow

LIVER = 5


def test_the_default_hollow_on_3_mm_voxels_works_and_a_thinner_shell_is_greyed_out(shared_ct_edit_ui):
    ui = shared_ct_edit_ui(value=LIVER)
    st = ui.state
    panel = ui.frame_ui.panel
    ui.click_widget("edit:tool:hollow")
    before = st.labels.original().copy()
    assert hollow.shell_mm(st) == 3.0                 # the default follows the 3 mm voxels
    hollow.set_shell(st, 2.0)                         # thinner than a voxel
    ui.frame()
    why = panel.disabled["edit:hollow"]
    assert "thinner than the voxels" in why and "3 mm" in why and panel.disabled_lines["edit:hollow"]
    ui.click_widget("edit:hollow")                    # greyed out: nothing happens
    assert st.error is None and not st.history.undo_stack
    assert np.array_equal(st.labels.original(), before)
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
    panel = ui.frame_ui.panel
    ui.click_widget("edit:tool:margin")
    margin.set_margin(st, mm=1.0)
    ui.frame()
    assert "under one voxel" in panel.disabled["edit:margin_grow"]
    assert "3 mm or more" in panel.disabled["edit:margin_shrink"]
    ui.click_widget("edit:margin_grow")
    assert st.error is None and not st.history.undo_stack
    margin.set_margin(st, mm=3.0)
    ui.click_widget("edit:margin_shrink")
    assert st.error is None and len(st.history.undo_stack) == 1
