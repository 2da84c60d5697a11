"""Objects from strokes on a scan opened without labels: when the first object gets voxels the
3D view keeps the scan as faint context (the Render tab's 'context' ticked, said in the status
line) instead of dropping from the whole scan to one small object on black — the MR walk
(docs/walk-session9.md): "after the first Accept the MR was gone from 3D".  A scene opened
with objects, and a user who set 'context' themselves, keep what they had."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

from tagcast.model.state import ViewerState
from tagcast.viewer.actions import render_settings, scene
from tagcast.viewer.editor import objects, tools
from tagcast.viewer.editor import state as es

from tests.viewer.test_actions import synthetic_scene
from tests.viewer.test_editor import SIZE
from tests.viewer.test_empty_object_view import _lit_pixels_in_3d


def _ui(gl_ctx, tmp_path, monkeypatch, with_labels=False):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    from tagcast.viewer.headless_ui import HeadlessUI

    st = ViewerState()
    vol, labels, lut = synthetic_scene()
    if with_labels:
        scene.load_scene(st, vol, labels, lut)
    else:
        scene.load_scene(st, vol)                  # a scan, no labels yet
    ui = HeadlessUI(st, SIZE, ctx=gl_ctx)
    ui.frame()
    return ui


def _first_small_object(st):
    """New object, one small dab (a few voxels: a lesion-sized first object)."""
    value = objects.create_object(st, "first")
    tools.set_tool(st, "paint")
    es.set_value(st, value)
    tools.paint_stroke(st, [(24, 24, 24)], plane_axis=2)
    assert 0 < int((st.labels.original() == value).sum()) < 200


def test_the_scan_stays_as_context_once_the_first_object_has_voxels(gl_ctx, tmp_path, monkeypatch):
    ui = _ui(gl_ctx, tmp_path, monkeypatch)
    try:
        st = ui.state
        scan_only = _lit_pixels_in_3d(ui)
        _first_small_object(st)
        shown = _lit_pixels_in_3d(ui)
        assert st.settings.context                         # ticked in the Render tab
        assert "stays in the 3D view as faint context" in st.status
        assert shown > 0.5 * scan_only, (shown, scan_only)   # the scan is still there
    finally:
        ui.release()


def test_a_user_who_unticked_context_sees_the_objects_alone(gl_ctx, tmp_path, monkeypatch):
    ui = _ui(gl_ctx, tmp_path, monkeypatch)
    try:
        st = ui.state
        scan_only = _lit_pixels_in_3d(ui)
        render_settings.set_setting(st, context=False)     # the user's choice
        _first_small_object(st)
        alone = _lit_pixels_in_3d(ui)
        assert not st.settings.context and alone < 0.2 * scan_only, (alone, scan_only)
    finally:
        ui.release()


def test_a_scene_opened_with_objects_keeps_them_alone(gl_ctx, tmp_path, monkeypatch):
    ui = _ui(gl_ctx, tmp_path, monkeypatch, with_labels=True)
    try:
        st = ui.state
        _first_small_object(st)
        ui.frame()
        assert not st.settings.context
    finally:
        ui.release()


def test_labels_opened_over_the_scan_are_shown_as_they_come(gl_ctx, tmp_path, monkeypatch):
    """Opening a label file (or a Restore) over the scan shown alone is the user's scene, not
    an object drawn here: 'context' stays off, and the status line is not taken over."""
    ui = _ui(gl_ctx, tmp_path, monkeypatch)
    try:
        st = ui.state
        scene.replace_labels(st, synthetic_scene()[1])
        st.status = "opened labels"
        ui.frame()
        assert not st.settings.context and st.status == "opened labels"
    finally:
        ui.release()
