"""The Smooth tool says what its kernel is in voxels, and refuses one that changes nothing
(WALK, session 4): under Xvfb on the shared CT (3 mm voxels) the default 3 mm median kernel is a
single voxel, so Apply said "median smoothing of object 1 (3 mm): nothing changed" with no word
why.  The row under the kernel field now reads the kernel in voxels ("kernel 3x3x3 voxels", as
Slicer shows it); a one-voxel kernel is said there in orange and Apply is refused with the size
that works."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
from tagcast.viewer.editor import smoothing

from tests.viewer.test_grow_alone_says_so import _warning_pixels

LIVER = 5


def test_the_kernel_is_shown_in_voxels_and_a_one_voxel_kernel_is_refused(shared_ct_edit_ui):
    ui = shared_ct_edit_ui(value=LIVER)
    st = ui.state
    ui.click_widget("edit:tool:smoothing")
    img = ui.frame()
    note = ui.frame_ui.panel.rects["edit:smooth_kernel"]
    assert _warning_pixels(img, note) > 20                 # 3 mm on 3 mm voxels: said in orange
    before = st.labels.original().copy()
    steps = len(st.history.undo_stack)
    ui.click_widget("edit:smooth")
    assert "1 voxel" in (st.error or "") and "6 mm" in st.error
    assert len(st.history.undo_stack) == steps and np.array_equal(st.labels.original(), before)

    ui.click_widget("error_ok")                            # the user dismisses the message
    smoothing.set_smoothing(st, mm=6.0)
    img = ui.frame()
    assert smoothing.kernel_note(st) == ("kernel 3x3x3 voxels", True)
    assert _warning_pixels(img, ui.frame_ui.panel.rects["edit:smooth_kernel"]) == 0
    ui.click_widget("edit:smooth")
    assert st.error is None and len(st.history.undo_stack) == steps + 1, st.status
    assert not np.array_equal(st.labels.original() == LIVER, before == LIVER)


def test_kernel_voxels_follow_the_spacing():
    assert smoothing.kernel_voxels(3.0, (3, 3, 3)) == (1, 1, 1)
    assert smoothing.kernel_voxels(6.0, (3, 3, 3)) == (3, 3, 3)
    assert smoothing.kernel_voxels(3.0, (1, 1, 2.5)) == (3, 3, 1)
