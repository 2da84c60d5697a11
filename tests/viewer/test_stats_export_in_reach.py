"""The Stats tool with the table of many objects (41 on the shared CT with its TotalSegmentator
labels): Export CSV was drawn under the table, ~600 px below the bottom of a 1280×800 window, and
its 'overwrite' switch ran past the panel's right edge.  The export row comes before the table
and fits the panel."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
from tagcast.model.labels import labels_from_array
from tagcast.model.lut import LookupTable

from tests.viewer.test_actions import synthetic_scene


def test_export_and_its_switch_are_on_screen_with_41_objects(make_ui):
    vol, _, _ = synthetic_scene()
    lab = np.zeros(vol.data.shape, np.uint8)
    for v in range(1, 42):                             # 41 small objects
        i, j = divmod(v - 1, 7)
        lab[2 + 6 * i:5 + 6 * i, 2 + 6 * j:5 + 6 * j, 20:24] = v
    labels = labels_from_array(lab, affine=vol.affine, spacing=vol.spacing)
    ui = make_ui((1280, 800), scene=(vol, labels, LookupTable.for_values(labels.values)),
                 tab="Edit")
    ui.click_widget("edit:tool:statistics")
    ui.click_widget("edit:stats_compute")
    ui.frame()
    rects = ui.frame_ui.panel.rects
    panel_right = max(r[2] for k, r in rects.items() if k.startswith("edit:tool:"))
    for name in ("edit:stats_export", "overwrite:stats"):
        x0, y0, x1, y1 = rects[name]
        assert y1 <= ui.size[1], (name, rects[name])            # reachable without scrolling
        assert x1 <= ui.size[0] and x1 <= panel_right + 40, (name, rects[name], panel_right)
