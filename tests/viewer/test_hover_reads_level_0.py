"""The line under the mouse in a brick-cache scene (a big OME-Zarr whose state holds level 2)
reads level 0 — the true value and label of the voxel under the mouse, at level-0 indices, as a
click and the crosshair readout do.  It read the coarse level: over a checkerboard of 0 and 1000
it said 500 (the mean of 4×4×4 voxels), over the neighbour of a one-voxel rod 'label 7', and
coarse voxel indices.  (The chunks are read on a thread: :func:`hover_line` lets them arrive.)"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.viewer.fine_levels import fine_levels  # noqa: E402

from tests.viewer.test_fine_slices import ROD, _settle, ui, zarr_image  # noqa: E402,F401
from tests.waiting import HANG_S  # noqa: E402


def _over(ui, fine, x, y):
    """The window point over level-0 voxel (x, y) of the maximised axial view."""
    w, h = (int(fine.coarse_shape[n]) * fine.factor for n in (0, 1))
    r = ui.frame_ui.slice_rects["axial"]
    return r.x + (w - 1 - x + 0.5) / w * r.w, r.y + (h - 1 - y + 0.5) / h * r.h


def hover_line(ui, x=None, y=None) -> str:
    """The line under the mouse once its voxel's chunks have arrived (the mouse moved to window
    point (x, y) first, when given): a frame, the reader thread's reads, a frame."""
    if x is not None:
        ui.mouse(x, y)
    ui.frame()
    assert fine_levels(ui.state).wait_reads(HANG_S), "the voxel reads did not finish"
    ui.frame()
    return ui.frame_ui.hover_shown


def test_a_slice_view_reads_the_level_0_voxel_under_the_mouse(ui):
    st = ui.state
    fine = fine_levels(st)
    assert fine is not None and fine.level == 2
    _settle(ui)
    z = int(fine.cursor(st)[2])
    for x, value, obj in ((ROD[0], 0, "label 7"), (ROD[0] + 1, 1000, "no object")):
        assert hover_line(ui, *_over(ui, fine, x, ROD[1])) == (
            f"axial: voxel ({x + 1}, {ROD[1] + 1}, {z + 1}): {value}, {obj}")
    assert st.labels.values[st.labels.ids[ROD[0] // 4, ROD[1] // 4, z // 4]] == 7   # coarse: 7


def test_the_3d_view_reads_level_0_inside_the_coarse_voxel_it_hits(ui):
    st = ui.state
    fine = fine_levels(st)
    ui.frame_ui.slice_views.maximised = None
    ui.frame()
    v = ui.frame_ui.view3d_rect
    text = hover_line(ui, v.x + v.w / 2, v.y + v.h / 2)   # the ball (label 3) fills the middle
    assert text.startswith("3D: voxel (") and text.endswith(
        "(the object's voxel nearest the centre of the level-2 voxel the 3D view hit)"), text
    shown = tuple(int(i) - 1 for i in text[len("3D: voxel ("):text.index(")")].split(", "))
    value, label = fine.voxel(shown)
    assert f"): {value:g}, label {label}" in text and label == 3
    assert all(i % 4 == 2 for i in shown)            # level-0 indices: inside the ball, the centre
    assert np.all(np.array(shown) < fine.shape0)


def test_scrolling_one_level_0_plane_updates_the_line(ui):
    """A wheel notch moves one level-0 plane, often inside the same coarse voxel: the line must
    follow the plane, not keep the last one's."""
    st = ui.state
    fine = fine_levels(st)
    _settle(ui)
    from tagcast.viewer.actions import slices as slices_actions

    hover_line(ui, *_over(ui, fine, ROD[0] + 1, ROD[1]))
    for _ in range(3):
        z = int(fine.cursor(st)[2])
        text = hover_line(ui)
        assert f", {z + 1}): " in text and "reading" not in text, text
        slices_actions.scroll_slice(st, "axial", 1)
        _settle(ui)
