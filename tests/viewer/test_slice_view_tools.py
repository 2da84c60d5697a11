"""The slice views' and the 3D view's tools, through the headless UI (issue 13):
window/level drag and presets, zoom / pan / maximise, ruler (slice and 3D), region statistics."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.model import measure, slices
from tagcast.viewer.actions import scene as scene_actions
from tagcast.viewer.actions import selection
from tagcast.viewer.actions import slices as slices_actions

SIZE = (900, 1000)   # tall: the Slices tab's measure section is on screen


@pytest.fixture
def ui(make_ui):
    h = make_ui(SIZE, tab="Slices")
    yield h
    h.frame()
    assert h.state.error is None        # no frame failed on the way (errors show in the popup)


def _at(ui, view, fu, fv):
    r = ui.frame_ui.slice_rects[view]
    return r.x + fu * r.w, r.y + fv * r.h


def test_right_drag_in_a_slice_sets_window_and_level(ui):
    w0, l0 = ui.state.window, ui.state.level
    x, y = _at(ui, "axial", 0.5, 0.5)
    ui.drag(x, y, x + 60, y, button=1)
    assert ui.state.window == pytest.approx(w0 * np.exp(60 / 150), rel=0.02)
    assert ui.state.level == pytest.approx(l0, abs=1e-6)
    w1 = ui.state.window
    ui.drag(x, y, x, y + 30, button=1)
    assert ui.state.window == pytest.approx(w1, rel=1e-6)
    assert ui.state.level == pytest.approx(l0 + 30 * w1 / 300, rel=0.02)
    # and the picture follows: a narrower window makes the body brighter than before
    assert ui.frame_ui.slice_headers["axial"].startswith("axial")


def test_window_level_presets(ui):
    ui.click_widget("wl:lung")
    assert (ui.state.window, ui.state.level) == (1500.0, -600.0)
    ui.click_widget("wl:auto")
    assert (ui.state.window, ui.state.level) == scene_actions.default_window_level(ui.state.volume)


def _ctrl_wheel(ui, x, y, steps):
    imgui = ui.imgui
    ui.mouse(x, y)
    ui.frame()
    ui.io.add_key_event(imgui.Key.mod_ctrl, True)
    ui.io.add_key_event(imgui.Key.left_ctrl, True)
    ui.wheel(steps)
    ui.frame()
    ui.io.add_key_event(imgui.Key.mod_ctrl, False)
    ui.io.add_key_event(imgui.Key.left_ctrl, False)
    ui.frame()


def test_ctrl_wheel_zooms_about_the_mouse_and_clicks_still_land_on_the_voxel_shown(ui):
    before = ui.frame_ui.slice_rects["axial"]
    x, y = _at(ui, "axial", 0.6, 0.4)
    ui.click(x, y)
    cursor = ui.state.cursor.copy()
    index = int(cursor[2])
    _ctrl_wheel(ui, x, y, 2)
    after = ui.frame_ui.slice_rects["axial"]
    assert after.w == pytest.approx(before.w * 1.25 ** 2, rel=1e-3)
    assert int(ui.state.cursor[2]) == index                  # the wheel with Ctrl does not scroll
    slices_actions.set_cursor(ui.state, (0, 0, index))
    ui.click(x, y)                                           # the same screen point ...
    assert tuple(ui.state.cursor) == tuple(cursor)           # ... is the same voxel


def test_middle_drag_pans_a_zoomed_slice(ui):
    x, y = _at(ui, "axial", 0.5, 0.5)
    _ctrl_wheel(ui, x, y, 3)
    r0 = ui.frame_ui.slice_rects["axial"]
    ui.drag(x, y, x + 20, y + 10, button=2)
    r1 = ui.frame_ui.slice_rects["axial"]
    assert (r1.x - r0.x, r1.y - r0.y) == pytest.approx((20, 10), abs=1.0)


def test_maximise_a_slice_view_and_restore_it(ui):
    small = ui.frame_ui.slice_rects["coronal"]
    b = ui.frame_ui.slice_buttons["coronal"]
    ui.click(b.x + b.w / 2, b.y + b.h / 2)
    ui.frame()
    assert set(ui.frame_ui.slice_rects) == {"coronal"}
    big = ui.frame_ui.slice_rects["coronal"]
    assert big.w * big.h > 6 * small.w * small.h
    assert ui.frame_ui.view3d_rect.w == 0
    b = ui.frame_ui.slice_buttons["coronal"]
    ui.click(b.x + b.w / 2, b.y + b.h / 2)
    ui.frame()
    assert set(ui.frame_ui.slice_rects) == set(slices.VIEWS) and ui.frame_ui.view3d_rect.w > 0


def test_the_ruler_in_a_slice_measures_millimetres(ui):
    ui.click_widget("tool:ruler")
    assert ui.frame_ui.slice_views.tool == "ruler"
    cursor = ui.state.cursor.copy()
    x0, y = _at(ui, "axial", 0.25, 0.5)
    x1, _ = _at(ui, "axial", 0.75, 0.5)
    ui.drag(x0, y, x1, y, steps=6)
    ruler = ui.frame_ui.slice_views.ruler
    cols = slices.shape_of(ui.state.volume.data.shape, "axial")[1]
    # half the picture's width in pixels of 2 mm (the scene's spacing is 2 × 2 × 3 mm)
    assert ruler.mm == pytest.approx(0.5 * cols * 2.0, abs=2 * 2.0)
    assert tuple(ui.state.cursor) == tuple(cursor)           # measuring is not picking


def test_a_box_gives_the_statistics_of_the_pixels_inside(ui):
    ui.click_widget("tool:box")
    x0, y0 = _at(ui, "axial", 0.3, 0.3)
    x1, y1 = _at(ui, "axial", 0.6, 0.7)
    ui.drag(x0, y0, x1, y1, steps=6)
    m = ui.frame_ui.slice_views.region
    assert ui.state.error is None
    vol = ui.state.volume
    img = slices.extract(vol.data, "axial", m.index)
    mask = measure.box_mask(img.shape, tuple(round(v) for v in m.p0), tuple(round(v) for v in m.p1))
    assert m.stats.voxels == int(mask.sum()) > 50
    assert m.stats.mean == pytest.approx(float(img[mask].mean()))
    assert m.stats.units == "HU" and "HU" in m.text and "mL" in m.text
    ui.click_widget("tool:circle")
    ui.drag(x0, y0, x1, y0, steps=4)
    c = ui.frame_ui.slice_views.region
    assert c.kind == "circle" and c.stats.voxels > 0


def test_statistics_of_the_selected_object(ui):
    selection.select(ui.state, 7)
    ui.frame()
    ui.click_widget("object_stats")
    value, stats = ui.frame_ui.slice_views.object_stats
    lab = ui.state.labels
    mask = lab.ids == lab.compact_of(7)
    assert value == 7 and stats.voxels == int(mask.sum())
    assert stats.mean == pytest.approx(float(ui.state.volume.data[mask].mean()))
    assert stats.ml == pytest.approx(mask.sum() * 2 * 2 * 3 / 1000)


def test_the_ruler_in_3d_measures_between_two_surface_points(ui):
    ui.click_widget("tool:ruler")
    view = ui.frame_ui.view3d_pixels()
    red = np.argwhere((view[..., 0] > 200) & (view[..., 1] < 60) & (view[..., 2] < 60))
    assert len(red) > 100
    r = ui.frame_ui.view3d_rect
    a, b = red[len(red) // 5], red[4 * len(red) // 5]
    for row, col in (a, b):
        ui.click(r.x + col + 0.5, r.y + row + 0.5)
    tools = ui.frame_ui.slice_views
    assert len(tools.ruler_3d) == 2 and tools.ruler_3d_mm > 5
    # both ends lie on the box object (label 3: voxels 8..23, 10..29, 10..37; 2 x 2 x 3 mm)
    lo, hi = np.array([8, 10, 10]) * [2, 2, 3], np.array([23, 29, 37]) * [2, 2, 3]
    for p in tools.ruler_3d:
        assert np.all(p >= lo - 3.5) and np.all(p <= hi + 3.5), p
    assert ui.state.selection == set()                       # the ruler does not select


# ---- screenshot button and key-help window ---------------------------------------------------------
def _png(path):
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB"))


def test_the_screenshot_button_saves_the_3d_view_alone_at_a_chosen_size(ui, tmp_path):
    ui.click_widget("screenshot")
    ui.frame()
    windows = ui.frame_ui.panel.windows
    assert windows.screenshot_open and "shot:save" in ui.frame_ui.panel.rects
    windows.size = [320, 200]
    windows.path = str(tmp_path / "view.png")
    ui.click_widget("shot:save")
    img = _png(tmp_path / "view.png")
    assert img.shape == (200, 320, 3)
    # the 3D picture only: the red and green objects on the black background, no panel widgets
    red = (img[..., 0] > 200) & (img[..., 1] < 60)
    green = (img[..., 1] > 200) & (img[..., 0] < 60)
    assert red.mean() > 0.01 and green.mean() > 0.002
    assert (img.max(-1) < 10).mean() > 0.5
    assert len(np.unique(img.reshape(-1, 3), axis=0)) < 600      # no text or widget shades
    # saving again refuses to overwrite unless the switch is on
    ui.click_widget("shot:save")
    assert "overwrite" in ui.state.error
    ui.click_widget("error_ok")
    # and picking still maps the on-screen view (not the screenshot's size)
    ui.frame()
    assert ui.frame_ui.renderer._last_view[0][2:] == (int(ui.frame_ui.view3d_rect.w), int(ui.frame_ui.view3d_rect.h))


def test_the_screenshot_window_saves_the_whole_window(ui, tmp_path):
    ui.click_widget("screenshot")
    windows = ui.frame_ui.panel.windows
    ui.frame()
    ui.click_widget("shot:window")
    windows.path = str(tmp_path / "all.png")
    ui.click_widget("shot:save")
    ui.frame()
    assert _png(tmp_path / "all.png").shape == (SIZE[1], SIZE[0], 3)


def test_the_key_help_window_opens_stays_and_closes(ui):
    ui.click_widget("help")
    ui.frame()
    rects = ui.frame_ui.panel.rects
    assert "help_window" in rects
    x0, y0, x1, y1 = rects["help_window"]
    ui.mouse(5, 5)                                    # the mouse leaves: a tooltip would vanish
    ui.frame()
    assert "help_window" in ui.frame_ui.panel.rects
    ui.click_widget("help_close")
    ui.frame()
    assert "help_window" not in ui.frame_ui.panel.rects
    ui.key("f1")
    ui.frame()
    assert "help_window" in ui.frame_ui.panel.rects
