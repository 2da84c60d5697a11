"""The line under the mouse: over a slice view or the 3D view, the top left of the 3D view shows
the voxel index, the image value and the object (value and name) the mouse points at, as
napari's and Slicer's status bars do — with no texture upload and no raymarch for it
(counted)."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.model import slices
from tagcast.viewer.actions import lut as lut_actions
from tagcast.viewer.actions import slices as slices_actions


@pytest.fixture
def ui(make_ui, monkeypatch):
    ui = make_ui((800, 500))
    slices_actions.set_cursor(ui.state, (32, 30, 24))
    ui.frame()
    from tagcast.renderer import textures

    real = textures.write_rgba_picture
    ui.uploads = 0

    def counted(*a, **k):
        ui.uploads += 1
        return real(*a, **k)

    monkeypatch.setattr(textures, "write_rgba_picture", counted)
    return ui


def _over_voxel(ui, view, ijk):
    """Screen point over voxel ``ijk`` of slice view ``view`` (its plane holds ijk)."""
    r = ui.frame_ui.slice_rects[view]
    shape = ui.state.volume.data.shape
    row, col = slices.voxel_to_slice(view, ijk, shape)
    rows, cols = slices.shape_of(shape, view)
    return r.x + (col + 0.5) * r.w / cols, r.y + (row + 0.5) * r.h / rows


def test_a_slice_view_shows_voxel_value_and_object_under_the_mouse(ui):
    fu = ui.frame_ui
    renders = fu.renders
    ui.mouse(*_over_voxel(ui, "axial", (33, 31, 24)))       # in the lesion ball
    ui.frame()
    assert fu.hover_shown == "axial: voxel (34, 32, 25): 120 HU, label 7 lesion"
    ui.mouse(*_over_voxel(ui, "axial", (16, 20, 24)))       # in the liver box
    ui.frame()
    assert fu.hover_shown == "axial: voxel (17, 21, 25): 60 HU, label 3 liver"
    ui.mouse(*_over_voxel(ui, "axial", (40, 24, 24)))       # body, no object
    ui.frame()
    assert fu.hover_shown == "axial: voxel (41, 25, 25): 40 HU, no object"
    assert fu.renders == renders and ui.uploads == 0         # nothing drawn again for it
    assert ui.state.cursor.tolist() == [32, 30, 24]          # hovering moves no crosshair


def test_the_readout_is_worked_out_only_when_the_mouse_moves(ui):
    fu = ui.frame_ui
    ui.mouse(*_over_voxel(ui, "coronal", (33, 30, 25)))
    ui.frame()
    assert fu.hover_shown.startswith("coronal: voxel (34, 31, 26)")
    n = fu.hover.updates
    for _ in range(4):
        ui.frame()
    assert fu.hover.updates == n


def test_the_3d_view_shows_the_object_the_editor_would_paint_on(ui):
    fu, st = ui.frame_ui, ui.state
    lut_actions.set_visible(st, 3, False)                    # only the ball is shown
    ui.frame()
    v = fu.view3d_rect
    centre = (np.asarray(st.volume.affine, float) @ np.array([32.0, 30.0, 24.0, 1.0]))[:3]
    px = slices_actions.project(st, centre, v.w, v.h)
    renders = fu.renders
    ui.mouse(v.x + px[0], v.y + px[1])
    ui.frame()
    line = fu.hover_shown
    assert line.startswith("3D: voxel (") and line.endswith("120 HU, label 7 lesion"), line
    ijk = tuple(int(s) - 1 for s in line[len("3D: voxel ("):line.index(")")].split(", "))
    assert st.labels.values[st.labels.ids[ijk]] == 7        # the voxel it names is the ball's
    assert fu.renders == renders                            # no raymarch for the readout
    ui.mouse(v.x + 3, v.y + 3)                              # a corner: nothing there
    ui.frame()
    assert fu.hover_shown == "3D: no visible object under the mouse"


def test_over_the_panel_the_line_is_empty(ui):
    ui.mouse(*_over_voxel(ui, "axial", (33, 31, 24)))
    ui.frame()
    assert ui.frame_ui.hover_shown
    x0, y0, x1, y1 = ui.frame_ui.panel.rects["status"]          # the panel
    ui.mouse(x0 + 5, y0 + 5)
    ui.frame()
    assert ui.frame_ui.hover_shown == ""


def test_the_line_is_drawn_over_the_3d_view(ui):
    fu = ui.frame_ui
    before = ui.frame()
    ui.mouse(*_over_voxel(ui, "axial", (33, 31, 24)))
    after = ui.frame()
    assert fu.hover_shown.startswith("axial: voxel")
    v = fu.view3d_rect                     # white text appears in its top left corner
    corner = (slice(int(v.y) + 8, int(v.y) + 24), slice(int(v.x) + 8, int(v.x) + 200))
    white = lambda img: int((img[corner][..., :3] > 230).all(axis=-1).sum())  # noqa: E731
    assert white(after) > white(before) + 20
