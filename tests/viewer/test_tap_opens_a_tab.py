"""A tap at a new place opens a tab (WALK, session 3): under Xvfb, ``xdotool mousemove X Y click
1`` on the Edit tab left the Objects tab open — the pointer's move and the press reached ImGui in
one frame, and a tab (an item that allows overlap) counts as hovered only from the frame after
the pointer arrived; a plain button ("?") opened.  A touch screen's tap is the same."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL


def _tap(ui, name):
    """Move, press and release queued before one frame (one poll of a fast tap), then frames."""
    x0, y0, x1, y1 = ui.frame_ui.panel.rects[name]
    x, y = (x0 + x1) / 2, (y0 + y1) / 2
    ui.mouse(x, y)
    ui.mouse(x, y, 0, True)
    ui.mouse(x, y, 0, False)
    for _ in range(4):
        ui.frame()


def test_a_tap_on_a_tab_opens_it(make_ui):
    ui = make_ui((1100, 720))
    ui.frame()
    assert ui.frame_ui.panel.open_tab == "Objects"
    for tab in ("Edit", "Slices", "File", "Objects"):
        _tap(ui, f"tab:{tab}")
        assert ui.frame_ui.panel.open_tab == tab, tab
