"""A long status line's tooltip stays inside the window (WALK5, session 8): the whole line of a
DICOM series with a missing slice ("about 1 slice appears to be missing …; resampled onto an even
3 mm step …: 1 slice of 60 is a linear interpolation …") came as one tooltip row wider than the
1280-pixel window, so its end — how many slices were interpolated — was cut off there too."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

WARNING = ("about 1 slice appears to be missing (gaps at 43.6–49.6 mm along the slice normal; "
           "usual step 3 mm); resampled onto an even 3 mm step along the slice normal (every "
           "voxel at its true position): 1 slice of 60 is a linear interpolation of the acquired "
           "slices around it")


def test_the_status_tooltip_wraps_inside_the_window(make_ui):
    ui = make_ui((800, 500))
    ui.state.status = WARNING
    ui.frame()
    x0, y0, x1, y1 = ui.frame_ui.panel.rects["status"]
    ui.mouse((x0 + x1) / 2, (y0 + y1) / 2)
    ui.frame()
    ui.frame()
    tip = ui.imgui.internal.find_window_by_name("##Tooltip_00")
    assert tip is not None and tip.active, "no tooltip over the cut status line"
    assert tip.pos.x >= 0 and tip.pos.x + tip.size.x <= 800, (tip.pos.x, tip.size.x)
    assert tip.content_size.x <= tip.size.x, (tip.content_size.x, tip.size.x)   # none cut off
    assert tip.size.y > 3 * ui.imgui.get_font_size()          # several rows: the whole text
