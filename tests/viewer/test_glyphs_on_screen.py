"""Every character of the status line and the help is one the panel's font can draw (WALK,
session 3): ImGui's default font holds Latin-1 only, and '…', '—', '≤' came out as '?' — the
brick-cache budget hint read "… --gpu-budget 1.8 would show?", New object's note "liver ? object
5 is also named 'liver'"."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL


def _missing(ui, text):
    font = ui.imgui.get_font()
    return sorted({c for c in text if c.strip() and not font.is_glyph_in_font(ord(c))})


def test_the_status_line_draws_only_glyphs_the_font_has(make_ui):
    ui = make_ui((800, 500))
    assert set(_missing(ui, "…—≤")) == {"…", "—", "≤"}    # what the font lacks (the test can fail)
    ui.state.status = ("created object 118: liver — object 5 is also named 'liver'; threshold "
                       "100 … 200, 1 ≤ x; budget full: showing level 1 here; --gpu-budget 1.8 "
                       "would show level 0 " * 3)
    ui.frame()
    shown = ui.frame_ui.panel.status_shown
    assert shown.startswith("created object 118: liver - object 5") and shown.endswith("...")
    assert _missing(ui, shown) == []


def test_the_help_and_the_error_text_draw_only_glyphs_the_font_has(make_ui):
    from tagcast.viewer.glyphs import on_screen
    from tagcast.viewer.panel import HELP

    ui = make_ui((800, 500))
    assert _missing(ui, on_screen(HELP)) == []
    err = "threshold range 5 … 1: expected finite low ≤ high — give the low end first"
    assert on_screen(err) == "threshold range 5 ... 1: expected finite low <= high - give the low end first"
    assert _missing(ui, on_screen(err)) == []
