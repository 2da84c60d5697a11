"""The Objects table (names, opacity drags, filters) and the Segment tab's results, through the
headless UI (issue 13)."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.model.labels import labels_from_array
from tagcast.model.state import ViewerState
from tagcast.viewer.actions import lut as lut_actions
from tagcast.viewer.actions import render_settings, scene, slices

from tests.viewer.test_actions import synthetic_scene
from tests.waiting import HANG_S

SIZE = (800, 500)


def _ui(gl_ctx, state):
    from tagcast.viewer.headless_ui import HeadlessUI

    h = HeadlessUI(state, SIZE, ctx=gl_ctx)
    h.frame()
    return h


@pytest.fixture
def ui(gl_ctx, tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    state = ViewerState()
    vol, labels, lut = synthetic_scene()
    lut.update(3, name="lung_lower_lobe_right_with_a_long_name")
    scene.load_scene(state, vol, labels, lut)
    render_settings.set_setting(state, shading=False)
    h = _ui(gl_ctx, state)
    yield h
    h.release()


def _hover(ui, name):
    x0, y0, x1, y1 = ui.frame_ui.panel.rects[name]
    ui.mouse((x0 + x1) / 2, (y0 + y1) / 2)
    ui.frame()
    ui.frame()


def test_hovering_a_cut_name_shows_it_whole(ui):
    _hover(ui, "name:3")
    assert ui.frame_ui.panel.tabs["Objects"].tooltip == "3: lung_lower_lobe_right_with_a_long_name"


def test_the_name_column_is_wide_and_ml_shows_voxels_on_hover(ui):
    x0, _, x1, _ = ui.frame_ui.panel.rects["name:3"]
    assert x1 - x0 >= 140                                    # 100 px with a voxels column too
    _hover(ui, "ml:7")
    n = int((ui.state.labels.ids == ui.state.labels.compact_of(7)).sum())
    assert ui.frame_ui.panel.tabs["Objects"].tooltip.startswith(f"{n} voxels, ")


def test_a_short_alpha_drag_changes_opacity_a_little(ui):
    lut_actions.set_opacity(ui.state, 3, 0.45, merge=False)
    lut_actions.seal(ui.state)
    x0, y0, x1, y1 = ui.frame_ui.panel.rects["alpha:3"]
    assert x1 - x0 >= 60                                     # was 36 px
    ui.drag((x0 + x1) / 2, (y0 + y1) / 2, (x0 + x1) / 2 - 14, (y0 + y1) / 2, steps=7)
    a = ui.state.lut.entry(3).rgba[3]
    assert 0.2 < a < 0.4, a                                  # was 0.45 -> 0 for 14 px
    _hover(ui, "alpha:3")
    assert "Ctrl+click" in ui.frame_ui.panel.tabs["Objects"].tooltip


def test_show_only_the_filtered_rows_is_one_click(ui):
    lut_actions.set_filter(ui.state, "lesion")
    ui.frame()
    ui.click_widget("show_only")
    assert ui.state.lut.entry(7).visible and not ui.state.lut.entry(3).visible
    ui.key("z", ctrl=True)                                   # one undo step
    assert ui.state.lut.entry(3).visible


def test_the_slice_readout_names_the_label(ui):
    ui.frame_ui.panel.tab = "Slices"
    ui.frame()
    slices.set_cursor(ui.state, (32, 30, 24))               # inside the ball (label 7, "lesion")
    ui.frame()
    readout = ui.frame_ui.panel.tabs["Slices"].readout
    assert "label 7 lesion" in readout and "HU" in readout


def test_a_volume_without_labels_says_what_to_do(gl_ctx, tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    state = ViewerState()
    vol, _, _ = synthetic_scene()
    scene.load_scene(state, vol, None, None)
    ui = _ui(gl_ctx, state)
    try:
        ui.frame()
        rects = ui.frame_ui.panel.rects
        assert {"hint:segment", "hint:file"} <= set(rects)
        ui.click_widget("hint:segment")
        ui.frame()
        ui.frame()                                            # ImGui selects a tab a frame later
        assert ui.frame_ui.panel.open_tab == "Segment"
    finally:
        ui.release()


def test_automatic_classes_let_the_user_see_in(gl_ctx, tmp_path, monkeypatch):
    """The Segment tab's result: the big outer classes are faint, the small inner one clear."""
    from tagcast.viewer.tabs.segment import see_through_lut

    n = 40
    idx = np.stack(np.mgrid[:n, :n, :n], -1).astype(float)
    r = np.linalg.norm(idx - 19.5, axis=-1)
    lab = np.select([r < 4, r < 12, r < 19], [3, 2, 1], 0).astype(np.int32)   # shells and a core
    labels = labels_from_array(lab, affine=np.eye(4), spacing=(1, 1, 1))
    lut = see_through_lut(labels)
    alphas = {v: lut.entry(v).rgba[3] for v in (1, 2, 3)}
    assert alphas[1] < 0.1 and alphas[1] < alphas[2] < alphas[3] <= 0.6
    # and in the 3D view the core shows through both shells
    from tagcast.model.volume import Volume

    lut.update(3, rgba=(0.0, 1.0, 0.0, lut.entry(3).rgba[3]))
    for v in (1, 2):
        lut.update(v, rgba=(1.0, 0.0, 0.0, lut.entry(v).rgba[3]))
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    state = ViewerState()
    scene.load_scene(state, Volume(lab.astype(np.float32), (1.0, 1.0, 1.0), np.eye(4)), labels, lut)
    render_settings.set_setting(state, shading=False, mode="membership")
    ui = _ui(gl_ctx, state)
    try:
        view = ui.frame_ui.view3d_pixels()
        h, w = view.shape[:2]
        centre = view[h // 2 - 2:h // 2 + 2, w // 2 - 2:w // 2 + 2, :3].astype(int)
        assert centre[..., 1].mean() > 40                     # the green core is visible
    finally:
        ui.release()


def test_the_segment_tab_applies_see_through_opacities(ui, monkeypatch):
    from tagcast.viewer import segment_job

    shape = ui.state.volume.data.shape

    def fake_segment(image, progress=None, cancel=None, **kw):
        class R:
            labels = np.where(np.indices(shape)[0] < 24, 1, 2).astype(np.int32)
            labels[20:24, 20:24, 20:24] = 3
        return R()

    real = segment_job.SegmentJob
    monkeypatch.setattr(segment_job, "SegmentJob", lambda *a, **k: real(*a, segment_fn=fake_segment, **k))
    ui.frame_ui.panel.tab = "Segment"
    ui.frame()
    ui.click_widget("seg_run")
    ui.frame_ui.panel.tabs["Segment"].job.wait(HANG_S)
    ui.frame()
    alphas = [ui.state.lut.entry(v).rgba[3] for v in (1, 2, 3)]
    assert max(alphas[:2]) < 0.1 and alphas[2] == pytest.approx(0.6)


def test_ct_without_a_unit_in_the_file_is_measured_in_hu():
    from tagcast.model.volume import Volume
    from tagcast.viewer.slice_tools import display_units

    ct = np.full((8, 8, 8), -1000, np.int16)
    ct[2:6, 2:6, 2:6] = 1200
    assert display_units(Volume(ct, (1.0, 1.0, 1.0), np.eye(4))) == "HU"       # NIfTI: no unit
    mr = np.linspace(0, 1, 512, dtype=np.float32).reshape(8, 8, 8)
    assert display_units(Volume(mr, (1.0, 1.0, 1.0), np.eye(4))) == ""
    assert display_units(Volume(mr, (1.0, 1.0, 1.0), np.eye(4), metadata={"units": "ms"})) == "ms"
