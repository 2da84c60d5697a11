"""A Scissors outline drawn faster than the frames keeps every corner (WALK, session 4): under
Xvfb a square outline dragged in the axial view of the shared CT (four corners, 80 ms apart,
while a frame took ~300 ms on llvmpipe) cut nothing — "scissors: erase inside in slice 16:
nothing changed" — because only the pointer's place at each frame reached the outline (three
points nearly on one line).  The viewer now hands the effect every pointer move between frames,
in the slice views and in the 3D view."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
from tagcast.segmentation import editing
from tagcast.viewer.actions import slices as slices_actions
from tagcast.viewer.editor import scissors

from tests.viewer.test_edit_label_tools import scissors_square_in_3d, tall_ui  # noqa: F401 - the fixture
from tests.viewer.test_editor import _file, _slice_xy


def _quick_outline(ui, pts):
    """Press at the first point, then every other point and the release before one frame."""
    ui.mouse(*pts[0])
    ui.frame()
    ui.mouse(*pts[0], 0, True)
    ui.frame()
    for p in pts[1:]:
        ui.mouse(*p)                       # no frame between the moves: a quick hand
    ui.frame()
    ui.mouse(*pts[-1], 0, False)
    ui.frame()


def test_a_quick_outline_in_a_slice_cuts_all_it_encloses(tall_ui):  # noqa: F811
    ui = tall_ui
    st = ui.state
    slices_actions.set_cursor(st, (16, 20, 20))
    ui.click_widget("edit:tool:scissors")
    scissors.set_scissors(st, slice_only=True)
    ui.frame()
    before = _file(st).copy()
    corners = [(10, 12, 20), (22, 12, 20), (22, 28, 20), (10, 28, 20), (10, 13, 20)]
    _quick_outline(ui, [_slice_xy(ui, "axial", c) for c in corners])
    assert len(st.history.undo_stack) == 1, (st.status, st.error)
    want = editing.scissors(before, [c[:2] for c in corners], axis=2, index=20)
    assert np.array_equal(_file(st), want) and (want != before).sum() > 100


def test_a_quick_outline_in_the_3d_view_cuts_all_it_encloses(tall_ui):  # noqa: F811
    ui = tall_ui
    st = ui.state
    before, v, pts = scissors_square_in_3d(ui)
    _quick_outline(ui, pts)
    assert len(st.history.undo_stack) == 1, (st.status, st.error)
    outline = [(x - v.x, y - v.y) for x, y in pts]
    want = editing.scissors(before, outline, projection=scissors.camera_projection(st, v.w, v.h))
    assert np.array_equal(_file(st), want) and (want != before).sum() > 100
