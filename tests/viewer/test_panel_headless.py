"""The whole UI drawn headless (ImGui into an EGL framebuffer): panel pixels, widget clicks become
state changes, and the 3D view answers (hide → colour gone, recolour → new colour, pick, drag)."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.model.state import ViewerState
from tagcast.viewer.actions import camera, render_settings
from tagcast.viewer.actions import lut as lut_actions
from tagcast.viewer.actions import scene as scene_actions
from tagcast.viewer.actions import slices as slices_actions
from tagcast.viewer.actions import undo as undo_actions

from tests.viewer.test_actions import synthetic_scene
from tests.waiting import HANG_S

SIZE = (800, 500)


@pytest.fixture
def ui(make_ui):
    return make_ui(SIZE)


def _share(img, rgb, tol=40):
    """Fraction of pixels close to an RGB colour."""
    d = np.abs(img[..., :3].astype(int) - np.array(rgb)).max(axis=-1)
    return float((d <= tol).mean())


def _view3d(ui):
    return ui.frame_ui.view3d_pixels()


def test_the_panel_and_the_views_are_drawn(ui):
    img = ui.frame()
    assert img.shape == (SIZE[1], SIZE[0], 4)
    panel = ui.frame_ui.panel.rects
    for name in ("undo", "filter", "visible:3", "visible:7", "colour:7", "tab:Render"):
        assert name in panel
    x0, y0, x1, y1 = (int(v) for v in panel["filter"])
    assert x0 >= SIZE[0] - 460                          # the panel is on the right
    region = img[:, SIZE[0] - 400:]
    assert len(np.unique(region[..., :3].reshape(-1, 3), axis=0)) > 20   # text and widgets
    # slice strip: the axial slice shows grey tissue
    r = ui.frame_ui.slice_rects["axial"]
    tile = img[int(r.y):int(r.y + r.h), int(r.x):int(r.x + r.w)]
    assert _share(tile, (128, 128, 128), tol=10) > 0.1


def test_the_3d_view_shows_both_objects(ui):
    v = _view3d(ui)
    assert _share(v, (255, 0, 0)) > 0.01 and _share(v, (0, 255, 0)) > 0.003


def test_clicking_visible_hides_the_object_in_3d_and_ctrl_z_brings_it_back(ui):
    assert _share(_view3d(ui), (0, 255, 0)) > 0.003
    ui.click_widget("visible:7")
    assert ui.state.lut.entry(7).visible is False
    assert _share(_view3d(ui), (0, 255, 0)) == 0.0
    ui.key("z", ctrl=True)
    assert ui.state.lut.entry(7).visible is True
    ui.frame()
    assert _share(_view3d(ui), (0, 255, 0)) > 0.003


def test_a_colour_edit_shows_next_frame_and_uploads_only_the_lut(ui):
    r = ui.frame_ui.renderer
    before = {k: dict(v) for k, v in r.upload_counts.items()}
    lut_actions.set_colour(ui.state, 3, (0.0, 0.0, 1.0))
    ui.frame()
    v = _view3d(ui)
    assert _share(v, (0, 0, 255)) > 0.01 and _share(v, (255, 0, 0)) == 0.0
    after = r.upload_counts
    assert after["lut"]["calls"] > before["lut"]["calls"]
    for name in ("intensity", "ids"):
        assert after[name] == before[name], name


def test_solo_and_filter_widgets_change_the_state(ui):
    ui.click_widget("solo:3")
    assert [ui.state.lut.entry(v).visible for v in (3, 7)] == [True, False]
    x0, y0, x1, y1 = ui.frame_ui.panel.rects["filter"]
    ui.click((x0 + x1) / 2, (y0 + y1) / 2)
    ui.type_text("les")
    ui.frame()
    ui.frame()
    assert ui.state.filter_text == "les"
    assert "visible:3" not in ui.frame_ui.panel.rects and "visible:7" in ui.frame_ui.panel.rects


def test_clicking_a_row_selects_it_and_centre_moves_the_camera(ui):
    ui.click_widget("row:7", at=(0.02, 0.5))          # on the id, left of the row's widgets
    assert ui.state.selection == {7}
    ui.click_widget("centre")
    assert np.allclose(ui.state.camera.target, [64, 60, 72])


def test_pick_in_the_3d_view_selects_the_object_under_the_mouse(ui):
    v = _view3d(ui)
    ys, xs = np.nonzero(np.all(v[..., :3] == (0, 255, 0), axis=-1))
    assert len(xs)
    y, x = int(np.median(ys)), int(np.median(xs))
    ui.click(x, y)
    assert ui.state.selection == {7}
    ys, xs = np.nonzero(np.all(v[..., :3] == (0, 0, 0), axis=-1))
    ui.click(int(xs[0]), int(ys[0]))
    assert ui.state.selection == set()


def test_a_drag_turns_the_view_at_reduced_resolution_and_refines_after(ui):
    before = _view3d(ui).copy()
    rect = ui.frame_ui.view3d_rect
    cx, cy = rect.x + rect.w / 2, rect.y + rect.h / 2
    az = ui.state.camera.azimuth
    ui.mouse(cx, cy)
    ui.frame()
    ui.mouse(cx, cy, 0, True)
    ui.frame()
    ui.mouse(cx + 60, cy)
    ui.frame()
    assert ui.state.interacting
    drag_size = ui.frame_ui.last_render_stats.size
    ui.mouse(cx + 120, cy)
    ui.frame()
    ui.mouse(cx + 120, cy, 0, False)
    ui.frame()
    assert not ui.state.interacting
    assert ui.state.camera.azimuth == pytest.approx(az - 120 * camera.ORBIT_DEG_PER_PX)
    full_size = ui.frame_ui.last_render_stats.size
    assert drag_size[0] < full_size[0] and drag_size[1] < full_size[1]
    after = _view3d(ui)
    assert np.mean(np.any(after != before, axis=-1)) > 0.01       # the picture turned


def test_idle_frames_do_not_raymarch_again(ui):
    n = ui.frame_ui.renders
    for _ in range(3):
        ui.frame()
    assert ui.frame_ui.renders == n
    lut_actions.set_opacity(ui.state, 3, 0.5)
    ui.frame()
    assert ui.frame_ui.renders == n + 1


def test_keys_switch_views_and_hide_the_panel(ui):
    ui.key("_5")
    assert ui.state.camera.elevation == 90.0
    ui.key("tab")
    assert not ui.state.panel_visible
    img = ui.frame()
    assert ui.frame_ui.view3d_rect.w == SIZE[0]
    assert "filter" not in ui.frame_ui.panel.rects
    assert img.shape[1] == SIZE[0]


def test_click_in_a_slice_moves_the_crosshair_and_selects(ui):
    from tagcast.model import slices

    st = ui.state
    slices_actions.set_cursor(st, (32, 30, 24))
    ui.frame()
    r = ui.frame_ui.slice_rects["axial"]
    row, col = slices.voxel_to_slice("axial", (33, 31, 24), st.volume.data.shape)
    rows, cols = slices.shape_of(st.volume.data.shape, "axial")
    ui.click(r.x + (col + 0.5) * r.w / cols, r.y + (row + 0.5) * r.h / rows)
    assert st.selection == {7}
    assert st.cursor.tolist() == [33, 31, 24]
    ui.mouse(r.x + 5, r.y + 5)
    ui.frame()
    ui.wheel(1)
    ui.frame()
    assert st.cursor[2] == 25                                  # scrolled one axial plane


def test_the_error_popup_shows_and_ok_closes_it(ui):
    ui.state.error = "bad.nii: not a NIfTI file"
    ui.frame()
    ui.frame()
    assert "error_ok" in ui.frame_ui.panel.rects
    ui.click_widget("error_ok")
    ui.frame()
    assert ui.state.error is None


def test_render_tab_widgets_change_settings(ui):
    ui.frame_ui.panel.tab = "Render"
    ui.frame()
    ui.frame()
    assert not ui.state.settings.cost_view
    ui.click_widget("cost_view")
    assert ui.state.settings.cost_view
    ui.click_widget("preset:bone")
    assert (ui.state.window, ui.state.level) == (1800.0, 400.0) and ui.state.settings.context
    assert "tf_point:0" in ui.frame_ui.panel.rects


def test_hidpi_renders_the_3d_view_at_framebuffer_resolution(gl_ctx):
    from tagcast.viewer.headless_ui import HeadlessUI

    state = ViewerState()
    scene_actions.load_scene(state, *synthetic_scene())
    with HeadlessUI(state, (400, 300), ctx=gl_ctx, fb_scale=2.0) as h:
        img = h.frame()
        assert img.shape == (600, 800, 4)
        r = h.frame_ui.view3d_rect
        assert h.frame_ui.view3d_pixels().shape[:2] == (round(r.h * 2), round(r.w * 2))


def test_a_zero_sized_window_draws_nothing_and_does_not_crash(gl_ctx):
    from tagcast.viewer.frame import layout
    from tagcast.viewer.headless_ui import HeadlessUI

    rects = layout(0, 0)
    assert all(r.w == 0 and r.h == 0 for r in rects.values())
    state = ViewerState()
    scene_actions.load_scene(state, *synthetic_scene())
    with HeadlessUI(state, (64, 64), ctx=gl_ctx) as h:
        h.size = (0, 0)
        h.frame()
        assert h.frame_ui.renders == 0


def test_wheel_zooms_and_right_drag_pans_the_3d_view(ui):
    rect = ui.frame_ui.view3d_rect
    cx, cy = rect.x + rect.w / 2, rect.y + rect.h / 2
    ui.mouse(cx, cy)
    ui.frame()
    ui.frame_ui.idle_refine_s = 0.0                      # refine on the first frame without wheel
    ui.wheel(2)
    ui.frame()
    assert ui.state.camera.zoom == pytest.approx(1.21)
    assert ui.state.interacting                          # a wheel burst renders at drag quality…
    ui.frame()
    assert not ui.state.interacting                      # …and refines when the wheel rests
    ui.drag(cx, cy, cx + 40, cy, button=1)
    assert ui.state.camera.pan[0] < 0                   # the scene follows the mouse to the right
    assert not ui.state.interacting


def test_file_tab_opens_a_typed_path_and_a_bad_one_shows_the_error(ui, tmp_path):
    from tagcast import io
    vol, labels, _ = synthetic_scene()
    io.write_labels(labels, tmp_path / "seg.nii.gz")
    (tmp_path / "broken.nii.gz").write_bytes(b"garbage")
    panel = ui.frame_ui.panel
    panel.tab = "File"
    ui.frame()
    panel.paths["labels"] = str(tmp_path / "seg.nii.gz")
    ui.click_widget("open_labels")
    panel.tabs["File"].wait(ui.state, HANG_S)               # read in the background, then applied
    assert ui.state.labels.path == str(tmp_path / "seg.nii.gz") and ui.state.history.can_undo
    panel.paths["volume"] = str(tmp_path / "broken.nii.gz")
    ui.click_widget("open_volume")
    panel.tabs["File"].wait(ui.state, HANG_S)
    assert ui.state.error and "broken.nii.gz" in ui.state.error
    ui.frame()
    assert "error_ok" in panel.rects                       # the popup, and the app goes on
    ui.click_widget("error_ok")
    assert ui.state.error is None and ui.state.volume is not None


def test_dragging_an_opacity_slider_renders_at_drag_quality_then_refines(ui):
    x0, y0, x1, y1 = ui.frame_ui.panel.rects["alpha:3"]
    y = (y0 + y1) / 2
    ui.mouse(x1 - 2, y)
    ui.frame()
    ui.mouse(x1 - 2, y, 0, True)
    ui.frame()
    ui.mouse(x0 + (x1 - x0) * 0.4, y)
    ui.frame()
    assert ui.state.lut.entry(3).rgba[3] < 0.8
    assert ui.state.interacting
    assert ui.frame_ui.last_render_stats.size[0] < ui.frame_ui.view3d_rect.w
    ui.mouse(x0 + (x1 - x0) * 0.3, y)
    ui.frame()
    ui.mouse(x0 + (x1 - x0) * 0.3, y, 0, False)
    ui.frame()
    ui.frame()
    assert not ui.state.interacting
    assert ui.frame_ui.last_render_stats.size[0] == ui.frame_ui.view3d_rect.w
    assert len(ui.state.history.undo_stack) == 1                    # one drag = one undo step


@pytest.fixture
def tall_ui(make_ui):
    """A taller screen: the Render tab's transfer-function editor is below 500 px."""
    return make_ui((900, 1000), shading=True)


def test_dragging_a_transfer_function_point_moves_it(tall_ui):
    ui = tall_ui
    panel = ui.frame_ui.panel
    panel.tab = "Render"
    ui.frame()
    ui.frame()
    assert panel.rects["tf_editor"][3] < 1000          # the editor is on screen
    pts = ui.state.settings.transfer_function
    lo, hi = panel.tabs["Render"]._hist[1][0], panel.tabs["Render"]._hist[1][-1]
    # a point that, with its left neighbour, lies inside the histogram's range (others are pinned
    # to the editor's edges)
    i = max(k for k in range(1, len(pts)) if lo <= pts[k - 1][0] and pts[k][0] <= hi)
    x0, y0, x1, y1 = panel.rects[f"tf_point:{i}"]
    ex0, ey0, ex1, ey1 = panel.rects["tf_editor"]
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    lx = (panel.rects[f"tf_point:{i - 1}"][0] + panel.rects[f"tf_point:{i - 1}"][2]) / 2
    ty = ey0 + (ey1 - ey0) * 0.75
    ui.drag(cx, cy, (lx + cx) / 2, ty, steps=3)       # halfway to the left neighbour, 3/4 down
    new = ui.state.settings.transfer_function
    assert len(new) == len(pts)
    assert [p for k, p in enumerate(new) if k != i] == [p for k, p in enumerate(pts) if k != i]
    assert new[i][0] == pytest.approx((pts[i - 1][0] + pts[i][0]) / 2, rel=0.05, abs=5)
    assert new[i][4] == pytest.approx(0.25, abs=0.06)  # 3/4 down the editor: opacity ≈ 0.25
    # dragging far to the left stops at the neighbour: the point keeps its place
    x0, y0, x1, y1 = panel.rects[f"tf_point:{i}"]
    ui.drag((x0 + x1) / 2, (y0 + y1) / 2, ex0 + 1, ty, steps=3)
    new2 = ui.state.settings.transfer_function
    assert new2[i][0] == pytest.approx(pts[i - 1][0]) and new2[i - 1] == pts[i - 1]


def test_slices_tab_outline_and_window(ui):
    panel = ui.frame_ui.panel
    panel.tab = "Slices"
    ui.frame()
    ui.click_widget("outline")
    assert ui.state.overlay_outline
    img = ui.frame()
    r = ui.frame_ui.slice_rects["axial"]
    tile = img[int(r.y):int(r.y + r.h), int(r.x):int(r.x + r.w)]
    # in outline mode the inside of the red box is grey again; only its border is red
    assert 0 < _share(tile, (255, 0, 0), tol=100) < 0.05
    ui.click_widget("overlay")
    assert not ui.state.show_overlay


def test_the_crosshair_is_drawn_in_the_3d_view_too(ui):
    from tagcast.model import slices

    camera.centre_on(ui.state, 7)
    ui.state.camera.orbit(35, 25)           # oblique, so no axis points straight at the eye
    img = ui.frame()
    x, y = ui.frame_ui.crosshair_3d
    patch = img[int(y) - 25:int(y) + 25, int(x) - 25:int(x) + 25]
    for view in ("axial", "coronal", "sagittal"):
        assert _share(patch, slices.VIEW_COLOURS[view], tol=30) > 0, view
    ui.state.show_crosshair = False
    img = ui.frame()
    patch = img[int(y) - 25:int(y) + 25, int(x) - 25:int(x) + 25]
    assert _share(patch, slices.VIEW_COLOURS["axial"], tol=30) == 0


def test_choosing_a_render_mode_in_the_table(ui):
    ui.click_widget("mode:7")                          # opens the list
    assert "mode:7=iso" in ui.frame_ui.panel.rects
    ui.click_widget("mode:7=iso")                      # (a popup settles its place in a frame)
    assert ui.state.lut.entry(7).mode == "iso" and ui.state.lut.entry(3).mode == "dvr"
    ui.key("z", ctrl=True)
    assert ui.state.lut.entry(7).mode == "dvr"


def test_renaming_in_the_table_is_one_undo_step(ui):
    ui.click_widget("name:7")
    ui.key("end")
    ui.type_text("_b2")
    ui.frame()
    ui.frame()
    assert ui.state.lut.entry(7).name == "lesion_b2"
    ui.click_widget("row:3", at=(0.02, 0.5))           # leave the field
    undo_actions.undo(ui.state)
    assert ui.state.lut.entry(7).name == "lesion"


def test_opening_labels_then_undo_back_to_no_labels_renders_each_step(ui):
    st = ui.state
    vol, labels, lut = synthetic_scene()
    scene_actions.load_scene(st, vol)                            # intensity only: baseline rendering
    ui.frame()
    assert _share(_view3d(ui), (0, 255, 0)) == 0.0
    scene_actions.replace_labels(st, labels, lut)
    ui.frame()
    assert _share(_view3d(ui), (0, 255, 0)) > 0.003         # tagged objects appear
    undo_actions.undo(st)
    ui.frame()
    assert st.labels is None and _share(_view3d(ui), (0, 255, 0)) == 0.0
    assert st.error is None


def test_an_exception_inside_a_frame_is_shown_and_later_frames_keep_working(ui, monkeypatch):
    # a tab that fails half-way (inside its own child windows and IDs): ImGui's frame must still
    # end, the error must reach the popup, and the next frames must draw normally
    panel = ui.frame_ui.panel
    tab = panel.tabs["Objects"]
    calls = {"n": 0}
    real_draw = tab.draw

    def failing_draw(imgui, st, frame):
        calls["n"] += 1
        if calls["n"] == 1:
            imgui.begin_disabled(True)     # imgui-bundle < 1.92.600 could not recover from this
            imgui.begin_child("half-drawn")
            imgui.push_id("x")
            raise ValueError("boom")
        real_draw(imgui, st, frame)

    monkeypatch.setattr(tab, "draw", failing_draw)
    ui.frame()
    assert "ValueError: boom" in (ui.state.error or "")
    ui.frame()                                   # the popup shows; no "Forgot to call Render()"
    assert "error_ok" in panel.rects
    ui.click_widget("error_ok")
    assert ui.state.error is None
    before = ui.frame()
    lut_actions.set_visible(ui.state, 7, False)
    after = ui.frame()
    assert (before != after).any()               # frames still draw what the state says


def test_sizes_that_cannot_make_a_framebuffer_are_one_line_errors(gl_ctx):
    from tagcast.errors import TagcastError
    from tagcast.viewer.headless_ui import HeadlessUI

    for size in ((0, 0), (0, 100), (100, 0), (-5, 100), (100000, 100)):
        with pytest.raises(TagcastError, match="headless UI size"):
            HeadlessUI(ViewerState(), size, ctx=gl_ctx)


def test_render_tab_saves_and_loads_the_transfer_function(tall_ui, tmp_path):
    ui = tall_ui
    panel = ui.frame_ui.panel
    panel.tab = "Render"
    ui.frame()
    path = tmp_path / "tf.json"
    panel.paths["tf"] = str(path)
    render_settings.apply_ct_preset(ui.state, "bone")
    ui.frame()
    assert panel.rects["save_tf"][3] < ui.size[1]        # on screen
    saved = list(ui.state.settings.transfer_function)
    ui.click_widget("save_tf")
    assert path.exists() and ui.state.error is None, ui.state.error
    render_settings.apply_ct_preset(ui.state, "lung")
    assert ui.state.settings.transfer_function != saved
    ui.click_widget("load_tf")
    assert [tuple(p) for p in ui.state.settings.transfer_function] == [tuple(map(float, p)) for p in saved]
    ui.click_widget("save_tf")                 # exists: the popup says so, in GUI terms
    assert ui.state.error and "exists" in ui.state.error
