"""Compute brings the whole statistics table into view: at 1280×800 the Stats section sits at
the bottom of the Edit tab, and the computed table ran off the panel's bottom — its sideways
scrollbar out of sight, so its last column read "surface" cut at the panel's edge with no way
visible to scroll to it (CT walk, docs/walk-ct-tools.md)."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL


def test_compute_scrolls_the_panel_to_the_whole_table(shared_ct_edit_ui):
    ui = shared_ct_edit_ui((1280, 800))
    ui.click_widget("edit:tool:statistics")
    ui.click_widget("edit:stats_compute")
    for _ in range(3):
        ui.frame()
    rects = ui.frame_ui.panel.rects
    x0, y0, x1, y1 = rects["edit:stats_table"]
    assert y1 <= 800 and y0 >= 0                      # the table's box, scrollbar included
    assert rects["edit:stats_export"][1] >= 0         # and the Export CSV row above it
    for _ in range(3):                                 # once: the user may scroll away again
        ui.frame()
    assert ui.frame_ui.panel.rects["edit:stats_table"] == rects["edit:stats_table"]
