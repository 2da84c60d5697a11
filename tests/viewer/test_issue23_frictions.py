"""Issue 23: the walkthrough's frictions, each clicked, typed or scrolled through the headless UI
(``make_ui`` in conftest.py: the whole viewer drawn into an EGL framebuffer)."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest

from tests.viewer.test_actions import synthetic_scene


def _three_objects():
    """The synthetic scene with a third object (9 'rib') beside the liver and the lesion."""
    from tagcast.model.labels import labels_from_array

    vol, labels, lut = synthetic_scene()
    data = labels.original()
    data[30:40, 8:14, 4:10] = 9
    lab = labels_from_array(data, affine=labels.affine, spacing=labels.spacing)
    lut.entries[9] = type(lut.entries[3])(9, "rib", (0.0, 0.0, 1.0, 1.0))
    return vol, lab, lut


def _visible(ui):
    return {v: ui.state.lut.entry(v).visible for v in (3, 7, 9)}


def test_unsolo_brings_back_only_what_was_shown_before_the_solo(make_ui):
    ui = make_ui((1280, 800), scene=_three_objects(), shading=True)
    ui.click_widget("visible:9")                 # hide the rib
    assert _visible(ui) == {3: True, 7: True, 9: False}
    ui.click_widget("solo:3")                    # the liver alone
    assert _visible(ui) == {3: True, 7: False, 9: False}
    ui.click_widget("solo:3")                    # solo again: as before the solo, rib hidden
    assert _visible(ui) == {3: True, 7: True, 9: False}
    ui.click_widget("solo:3")
    ui.click_widget("visible:7")                 # a visibility change after the solo ...
    ui.click_widget("visible:7")
    ui.click_widget("solo:3")                    # ... and the solo memory is not trusted
    assert _visible(ui) == {3: True, 7: True, 9: True}


def test_the_voxel_readout_counts_from_1_like_the_sliders(make_ui):
    ui = make_ui((1280, 800), shading=True, tab="Slices")
    ui.state.cursor[:] = (20, 31, 12)
    ui.frame()
    tab = ui.frame_ui.panel.tabs["Slices"]
    assert tab.readout.startswith("voxel (21, 32, 13):")
    assert (tab.plane_numbers["sagittal"], tab.plane_numbers["coronal"],
            tab.plane_numbers["axial"]) == (21, 32, 13)


def test_the_overwrite_refusal_names_the_switch_as_its_checkbox_reads(make_ui, tmp_path):
    from tagcast.viewer.actions import files

    ui = make_ui((1280, 800), shading=True)
    target = tmp_path / "table.json"
    target.write_text("keep me")
    ui.frame_ui.panel.paths["lut"] = str(target)
    ui.click_widget("save_lut")
    assert f"tick '{files.OVERWRITE_LABEL}' (next to the Save button)" in ui.state.error
    assert files.OVERWRITE_LABEL == "overwrite"     # what the checkbox beside Save reads
    ui.click_widget("error_ok")


def test_the_screenshot_window_forgets_saved_after_a_refused_save(make_ui, tmp_path):
    ui = make_ui((1280, 800), shading=True)
    ui.click_widget("screenshot")
    ui.frame()
    windows = ui.frame_ui.panel.windows
    windows.size = [64, 48]
    windows.path = str(tmp_path / "view.png")
    ui.click_widget("shot:save")
    assert windows.last_saved == str(tmp_path / "view.png")
    ui.click_widget("shot:save")                   # exists, overwrite off: refused
    assert "already exists" in ui.state.error
    assert windows.last_saved is None              # no "saved …" beside the refused Save


def _at(ui, view, fu, fv):
    r = ui.frame_ui.slice_rects[view]
    return r.x + fu * r.w, r.y + fv * r.h


def test_a_stray_ruler_click_keeps_the_measurement_and_measurements_can_be_deleted(make_ui):
    ui = make_ui((1280, 800), shading=True, tab="Slices")
    ui.click_widget("tool:ruler")
    x0, y = _at(ui, "axial", 0.25, 0.5)
    x1, _ = _at(ui, "axial", 0.75, 0.5)
    ui.drag(x0, y, x1, y, steps=6)
    tools = ui.frame_ui.slice_views
    ruler = tools.ruler
    assert ruler.mm > 20
    ui.click(*_at(ui, "axial", 0.4, 0.3))            # one stray click with the ruler
    assert tools.ruler is ruler and tools.ruler.mm == ruler.mm      # not a "0.0 mm" ruler
    ui.click_widget("measure:delete:ruler")
    ui.frame()
    assert tools.ruler is None and "measure:delete:ruler" not in ui.frame_ui.panel.rects
    ui.click_widget("tool:box")
    ui.drag(*_at(ui, "axial", 0.3, 0.3), *_at(ui, "axial", 0.6, 0.7), steps=6)
    region = tools.region
    assert region.stats.voxels > 50
    ui.click(*_at(ui, "axial", 0.5, 0.5))
    assert tools.region is region
    ui.click_widget("measure:delete:region")
    assert tools.region is None


def test_the_ruler_hint_leaves_the_status_line_with_the_tool(make_ui):
    ui = make_ui((1280, 800), shading=True, tab="Slices")
    ui.click_widget("tool:ruler")
    r = ui.frame_ui.view3d_rect
    ui.click(r.x + 3, r.y + 3)                         # the black corner: no surface there
    assert ui.state.status == "ruler: click on an object's surface"
    ui.click_widget("tool:none")
    assert ui.state.status == ""
    ui.frame()
    assert "ruler" not in ui.state.status
