"""The Smooth tool says what its kernel is in voxels, and refuses one that changes nothing
(WALK, session 4): under Xvfb on the shared CT (3 mm voxels) the default 3 mm median kernel is a
single voxel, so Apply said "median smoothing of object 1 (3 mm): nothing changed" with no word
why.  The row under the kernel field reads the kernel in voxels ("kernel 3x3x3 voxels", as
Slicer shows it); the default kernel follows the voxels (6 mm there: WALK2 found the first
press refused); a one-voxel kernel greys Apply out with the size that works beside it."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
from tagcast.viewer.editor import smoothing

LIVER = 5


def test_the_kernel_is_shown_in_voxels_and_a_one_voxel_kernel_is_greyed_out(shared_ct_edit_ui):
    ui = shared_ct_edit_ui(value=LIVER)
    st = ui.state
    panel = ui.frame_ui.panel
    ui.click_widget("edit:tool:smoothing")
    assert smoothing.kernel_mm(st) == 6.0                       # the default: 2 voxels across
    assert smoothing.kernel_note(st) == ("kernel 3x3x3 voxels", True)
    smoothing.set_smoothing(st, mm=3.0)
    ui.frame()
    why = panel.disabled["edit:smooth"]
    assert "1 voxel" in why and "6 mm" in why and panel.disabled_lines["edit:smooth"]
    before = st.labels.original().copy()
    steps = len(st.history.undo_stack)
    ui.click_widget("edit:smooth")                              # greyed out: nothing happens
    assert st.error is None and len(st.history.undo_stack) == steps
    assert np.array_equal(st.labels.original(), before)

    smoothing.set_smoothing(st, mm=6.0)
    ui.frame()
    assert panel.disabled["edit:smooth"] is None
    ui.click_widget("edit:smooth")
    assert st.error is None and len(st.history.undo_stack) == steps + 1, st.status
    assert not np.array_equal(st.labels.original() == LIVER, before == LIVER)


def test_the_refusal_stays_in_the_function_too(shared_ct_edit_ui):
    import pytest
    from tagcast.errors import TagcastError

    ui = shared_ct_edit_ui(value=LIVER)
    smoothing.set_smoothing(ui.state, mm=3.0)
    with pytest.raises(TagcastError, match="1 voxel here .* use 6 mm or more"):
        smoothing.smooth_object(ui.state, LIVER)


def test_kernel_voxels_follow_the_spacing():
    assert smoothing.kernel_voxels(3.0, (3, 3, 3)) == (1, 1, 1)
    assert smoothing.kernel_voxels(6.0, (3, 3, 3)) == (3, 3, 3)
    assert smoothing.kernel_voxels(3.0, (1, 1, 2.5)) == (3, 3, 1)
