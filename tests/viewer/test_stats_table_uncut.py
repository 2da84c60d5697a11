"""The Stats table shows every number whole (WALK, session 4): under Xvfb at 1280×800 the nine
columns were squeezed into the 460-unit panel, so the surface column read "2.61e+" and
"1.369e" (261038 mm² cut, in the exponent form) and the header "surfa".  Each column is now as
wide as its widest cell, the table scrolls sideways inside its box, and the numbers are written
plainly (mL, mean, SD to 0.1; mm² whole)."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

from tagcast.viewer.editor import label_tools as lt
from tagcast.viewer.editor.state import Tool
from tagcast.viewer.editor.statistics import HEADERS, StatsOptions, _cell


def test_no_cell_of_the_41_organ_table_is_cut_and_none_is_in_exponent_form(shared_ct_edit_ui):
    ui = shared_ct_edit_ui((1280, 800))
    ui.click_widget("edit:tool:statistics")
    ui.click_widget("edit:stats_compute")
    for _ in range(3):                     # fitted column widths settle over a frame or two
        ui.frame()
    rows = lt.options(ui.state, Tool.STATISTICS, StatsOptions).rows
    assert len(rows) == 41
    rects = ui.frame_ui.panel.rects
    for n in range(len(rows)):
        for i in range(len(HEADERS)):
            hx0, _, hx1, _ = rects[f"edit:stats_head:{i}"]
            cx0, _, cx1, _ = rects[f"edit:stats_cell:{n}:{i}"]
            assert cx1 - cx0 <= hx1 - hx0 + 0.5, (n, HEADERS[i])   # the text fits its column
    for r in rows:
        assert "e+" not in _cell(r.surface_mm2, 0) and "e+" not in _cell(r.volume_ml, 1)
    liver = next(r for r in rows if r.value == 5)
    assert _cell(liver.surface_mm2, 0) == str(round(liver.surface_mm2))


def test_cells_are_written_plainly():
    assert _cell(261038.4, 0) == "261038"
    assert _cell(2836.3812, 1) == "2836.4"
    assert _cell(-1041.0) == "-1041" and _cell(0.25) == "0.2"
    assert _cell(float("nan"), 1) == "" and _cell("liver") == "liver" and _cell(7) == "7"
