"""The Edit tab's label tools — Threshold, Scissors, Fill between slices, Smoothing, Margin,
Hollow, Logical operators, Statistics — on the viewer state: each apply is one undo step whose
undo/redo give back the voxels exactly, and the result equals the backend operation on the file
values; through the headless UI: the buttons, the threshold preview in the slices, a scissors
drag in the axial view."""

import csv
import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.errors import TagcastError
from tagcast.segmentation import editing
from tagcast.viewer.actions import slices as slices_actions
from tagcast.viewer.editor import (
    fill_between,
    hollow,
    logical,
    margin,
    scissors,
    smoothing,
    statistics,
    threshold,
    tools,
)
from tagcast.viewer.editor import state as es

from tests.viewer.test_editor import (  # noqa: F401
    _file,
    _slice_xy,
    _snap,
    _undo_redo_exact,
    state,
    ui,
)
from tests.waiting import HANG_S

SPACING = (2.0, 2.0, 3.0)   # the synthetic scene's voxels


def _one_step(state, apply, expected):
    """``apply()`` pushes exactly one undo step, the file values become ``expected``, and
    undo/redo restore both sides exactly."""
    before = _snap(state)
    n = len(state.history.undo_stack)
    assert apply() is not None
    assert len(state.history.undo_stack) == n + 1
    assert np.array_equal(_file(state), expected)
    _undo_redo_exact(state, before, _snap(state))


def test_margin_grow_and_shrink_in_mm(state):
    lab = _file(state).copy()
    margin.set_margin(state, mm=4.0)
    _one_step(state, lambda: margin.grow_margin(state, 3),
              editing.margin(lab, 3, 4.0, spacing=SPACING))
    lab = _file(state).copy()
    _one_step(state, lambda: margin.grow_margin(state, 7, -3.0),
              editing.margin(lab, 7, -3.0, spacing=SPACING))
    with pytest.raises(TagcastError, match="above 0"):
        margin.set_margin(state, mm=-1)


def test_hollow_smoothing_and_fill_between(state):
    lab = _file(state).copy()
    hollow.set_shell(state, 4.0)
    _one_step(state, lambda: hollow.hollow_object(state, 3), editing.hollow(lab, 3, 4.0, spacing=SPACING))
    lab = _file(state).copy()
    smoothing.set_smoothing(state, method="opening", mm=8.0)
    _one_step(state, lambda: smoothing.smooth_object(state, 7),
              editing.smooth(lab, 7, method="opening", mm=8.0, spacing=SPACING))
    smoothing.set_smoothing(state, method="joint", mm=2.0)
    lab = _file(state).copy()
    _one_step(state, lambda: smoothing.smooth_object(state, None),
              editing.smooth(lab, method="joint", mm=2.0, spacing=SPACING))


def test_fill_between_slices_of_an_object_drawn_every_4th_slice(state):
    lab = _file(state).copy()
    drawn = lab.copy()
    drawn[(drawn == 7)] = 0
    z = np.zeros(lab.shape, bool)
    z[:, :, ::4] = True
    drawn[(lab == 7) & z] = 7
    from tagcast.model.labels import labels_from_array

    state.labels = labels_from_array(drawn, affine=state.labels.affine, spacing=SPACING)
    state.labels_changed(None)
    fill_between.set_fill(state, axis=2)
    _one_step(state, lambda: fill_between.fill_between(state, 7),
              editing.fill_between_slices(drawn, 7, axis=2))
    got = _file(state) == 7
    truth = lab == 7
    truth[:, :, :20] = truth[:, :, 29:] = False     # drawn on slices 20, 24, 28: nothing beyond
    assert 2 * (got & truth).sum() / (got.sum() + truth.sum()) > 0.9


def test_logical_operators_against_the_backend(state):
    for op in ("add", "copy", "intersect", "invert"):
        lab = _file(state).copy()
        _one_step(state, lambda: logical.apply_logical(state, 3, op, 7),
                  editing.logical(op, lab, 3, None if op == "invert" else 7))
        from tagcast.viewer.actions import undo

        undo.undo(state)
    with pytest.raises(TagcastError, match="no object with label 9"):
        logical.apply_logical(state, 3, "add", 9)


def test_threshold_into_a_new_object_and_as_the_brush_range(state):
    lab = _file(state).copy()
    data = state.volume.data
    threshold.set_threshold(state, low=100, high=130)
    before = _snap(state)
    edit = threshold.apply_threshold(state, 11)         # a new object from the range
    assert edit is not None and len(state.history.undo_stack) == 1
    assert np.array_equal(_file(state) == 11, (data >= 100) & (data <= 130) & (lab == 0))
    assert 11 in state.object_values() and 11 in state.lut.entries
    from tagcast.viewer.actions import undo

    undo.undo(state)
    assert np.array_equal(_file(state), before[0]) and 11 not in state.object_values()
    threshold.set_threshold(state, low=100, high=130, overwrite=True)
    threshold.apply_threshold(state, 11)
    assert np.array_equal(_file(state) == 11, (data >= 100) & (data <= 130))
    threshold.use_as_brush_range(state)
    assert es.editor(state).intensity_range == (100.0, 130.0)
    with pytest.raises(TagcastError, match="low ≤ high"):
        threshold.set_threshold(state, low=5, high=1)


def test_scissors_in_a_slice_and_through_the_camera(state):
    lab = _file(state).copy()
    square = [(8, 8), (8, 20), (20, 20), (20, 8)]
    _one_step(state, lambda: scissors.cut_in_slice(state, square, 2),
              editing.scissors(lab, square, axis=2))
    scissors.set_scissors(state, slice_only=True, operation="fill_inside")
    es.set_value(state, 7)
    lab = _file(state).copy()
    _one_step(state, lambda: scissors.cut_in_slice(state, square, 2, 20),
              editing.scissors(lab, square, axis=2, index=20, value=7, operation="fill_inside"))
    # the 3D view: a square around the middle of the window cuts a tube along the view direction
    scissors.set_scissors(state, operation="erase_inside")
    lab = _file(state).copy()
    w, h = 400, 300
    proj = scissors.camera_projection(state, w, h)
    ring = [(150, 100), (250, 100), (250, 200), (150, 200)]
    _one_step(state, lambda: scissors.cut_through_camera(state, ring, w, h),
              editing.scissors(lab, ring, projection=proj))
    assert (_file(state) == 0).sum() > (lab == 0).sum()


def test_statistics_table_and_csv(state, tmp_path):
    rows = statistics.compute_stats(state)
    lab, data = _file(state), state.volume.data
    assert [r.value for r in rows] == [3, 7]
    for r in rows:
        sel = data[lab == r.value]
        assert r.voxels == sel.size and r.volume_ml == pytest.approx(sel.size * 12 / 1000)
        assert r.mean == pytest.approx(sel.mean()) and r.max == sel.max()
    out = tmp_path / "stats.csv"
    statistics.export_csv(state, str(out))
    table = list(csv.DictReader(out.open()))
    assert [(t["value"], t["name"]) for t in table] == [("3", "liver"), ("7", "lesion")]
    with pytest.raises(TagcastError, match="already exists"):
        statistics.export_csv(state, str(out))
    with pytest.raises(TagcastError, match=r"\.csv"):
        statistics.export_csv(state, str(tmp_path / "stats.txt"))


def test_nothing_changed_is_no_undo_step_and_says_so(state):
    scissors.set_scissors(state, operation="erase_inside", slice_only=False)
    assert scissors.cut_in_slice(state, [(0, 0), (0, 2), (2, 2), (2, 0)], 2) is None   # a corner: air
    assert "nothing changed" in state.status and not state.history.undo_stack
    with pytest.raises(TagcastError, match="choose the object"):
        margin.grow_margin(state, None)
    assert not state.history.undo_stack


# ---- through the headless UI ----------------------------------------------------------------------
@pytest.fixture
def tall_ui(gl_ctx, tmp_path, monkeypatch):
    """The editor tests' headless window, taller: the chosen tool's options below the grow and
    islands sections must be on the screen to be clicked."""
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    from tagcast.model.state import ViewerState
    from tagcast.viewer.actions import render_settings, scene
    from tagcast.viewer.headless_ui import HeadlessUI

    from tests.viewer.test_actions import synthetic_scene

    st = ViewerState()
    scene.load_scene(st, *synthetic_scene())
    render_settings.set_setting(st, shading=False)
    h = HeadlessUI(st, (900, 1000), ctx=gl_ctx)
    h.frame_ui.panel.tab = "Edit"
    h.frame()
    yield h
    h.release()


def test_every_label_tool_has_its_tool_button_and_shows_its_options_when_chosen(tall_ui):
    ui = tall_ui
    ui.frame()
    rects = ui.frame_ui.panel.rects
    options = {"scissors": "edit:scissors_op", "threshold": "edit:threshold_apply",
               "fill_between": "edit:fill", "smoothing": "edit:smooth", "margin": "edit:margin_grow",
               "hollow": "edit:hollow", "logical": "edit:logical", "statistics": "edit:stats_compute"}
    for tool, widget in options.items():
        x0, y0, x1, y1 = rects[f"edit:tool:{tool}"]
        assert x1 <= ui.size[0] and y1 <= ui.size[1]          # the tool row fits the panel
    for tool, widget in options.items():
        ui.click_widget(f"edit:tool:{tool}")
        ui.frame()
        shown = {w for w in options.values() if w in ui.frame_ui.panel.rects}
        assert shown == {widget}, (tool, shown)   # only the chosen tool's options: a short tab


def test_margin_button_is_one_undo_step_and_ctrl_z_undoes(tall_ui):
    ui = tall_ui
    st = ui.state
    es.set_value(st, 3)
    ui.click_widget("edit:tool:margin")
    before = _file(st).copy()
    v = ui.frame_ui.view3d_rect
    crop = (slice(int(v.y), int(v.y + v.h)), slice(int(v.x), int(v.x + v.w)))
    pic_before = ui.frame()[crop].copy()
    uploads = dict(ui.frame_ui.renderer.upload_counts.get("ids", {}))
    ui.click_widget("edit:margin_grow")
    assert np.array_equal(_file(st), editing.margin(before, 3, 3.0, spacing=SPACING))
    assert len(st.history.undo_stack) == 1 and not st.error
    pic_after = ui.frame()[crop]
    assert (pic_after != pic_before).any(axis=-1).sum() > 50          # the 3D view shows it
    sent = ui.frame_ui.renderer.upload_counts["ids"]["bytes"] - uploads.get("bytes", 0)
    assert 0 < sent < before.size                                      # the changed box only
    ui.key("z", ctrl=True)
    assert np.array_equal(_file(st), before)


def test_threshold_preview_tints_the_slice_and_apply_paints(tall_ui):
    ui = tall_ui
    st = ui.state
    slices_actions.set_cursor(st, (32, 30, 24))          # through the ball (120 HU)
    es.set_value(st, 3)                                   # red
    ui.click_widget("edit:tool:threshold")
    threshold.set_threshold(st, low=100, high=130)
    img = ui.frame()
    x, y = _slice_xy(ui, "axial", (32, 30, 24))           # in range: tinted towards red
    xo, yo = _slice_xy(ui, "axial", (24, 24, 24))         # body, 40 HU: out of range
    tools.set_tool(st, "navigate")
    plain = ui.frame()
    assert int(img[int(y), int(x), 0]) - int(img[int(y), int(x), 1]) > \
        int(plain[int(y), int(x), 0]) - int(plain[int(y), int(x), 1]) + 40
    assert (img[int(yo), int(xo)] == plain[int(yo), int(xo)]).all()
    before = _file(st).copy()
    ui.click_widget("edit:tool:threshold")
    ui.click_widget("edit:threshold_apply")
    data = st.volume.data
    assert np.array_equal(_file(st) == 3, (before == 3) | ((data >= 100) & (data <= 130) & (before == 0)))


def test_scissors_drag_in_the_axial_view_cuts_through_all_slices(tall_ui):
    ui = tall_ui
    st = ui.state
    slices_actions.set_cursor(st, (16, 20, 20))
    ui.click_widget("edit:tool:scissors")
    ui.frame()
    before = _file(st).copy()
    corners = [(10, 12, 20), (22, 12, 20), (22, 28, 20), (10, 28, 20), (10, 13, 20)]
    pts = [_slice_xy(ui, "axial", c) for c in corners]
    ui.mouse(*pts[0])
    ui.frame()
    ui.mouse(*pts[0], 0, True)
    ui.frame()
    for p in pts[1:]:
        ui.mouse(*p)
        ui.frame()
    ui.mouse(*pts[-1], 0, False)
    ui.frame()
    assert len(st.history.undo_stack) == 1, st.error
    cut = (before != 0) & (_file(st) == 0)
    inner = np.zeros(before.shape, bool)
    inner[11:22, 13:28, :] = True                   # inside the outline, every axial slice
    outer = np.ones(before.shape, bool)
    outer[10:23, 12:29, :] = False                  # clear of the outline
    assert np.array_equal(cut & inner, (before != 0) & inner) and (cut & inner).any()
    assert not cut[outer].any()
    assert len(set(np.nonzero(cut)[2])) > 20        # not only the drawn slice


def scissors_square_in_3d(ui):
    """Scissors chosen in ``ui``; the labels before, the 3D view's rect and an 80 x 60 closed
    square outline around its centre, in window pixels."""
    ui.click_widget("edit:tool:scissors")
    ui.frame()
    before = _file(ui.state).copy()
    v = ui.frame_ui.view3d_rect
    cx, cy = v.x + v.w / 2, v.y + v.h / 2
    pts = [(cx - 40, cy - 30), (cx + 40, cy - 30), (cx + 40, cy + 30), (cx - 40, cy + 30), (cx - 40, cy - 29)]
    return before, v, pts


def test_scissors_outline_in_the_3d_view_cuts_through_the_camera(tall_ui):
    ui = tall_ui
    st = ui.state
    before, v, pts = scissors_square_in_3d(ui)
    az = st.camera.azimuth
    ui.mouse(*pts[0])
    ui.frame()
    ui.mouse(*pts[0], 0, True)
    ui.frame()
    for p in pts[1:]:
        ui.mouse(*p)
        ui.frame()
    ui.mouse(*pts[-1], 0, False)
    ui.frame()
    assert len(st.history.undo_stack) == 1, st.error
    assert st.camera.azimuth == az                    # the drag was the outline, not an orbit
    outline = [(x - v.x, y - v.y) for x, y in pts]
    want = editing.scissors(before, outline, projection=scissors.camera_projection(st, v.w, v.h))
    assert np.array_equal(_file(st), want) and (want != before).sum() > 100
    ui.key("z", ctrl=True)
    assert np.array_equal(_file(st), before)


def test_an_object_without_voxels_is_named_not_its_compact_id(state):
    logical.apply_logical(state, 3, "add", 7)             # 7's voxels move to 3: 7 is empty
    assert 7 in state.object_values()
    with pytest.raises(TagcastError, match="modifier object 7 'lesion' has no voxels"):
        logical.apply_logical(state, 3, "subtract", 7)
    with pytest.raises(TagcastError, match="object 7 'lesion' has no voxels"):
        margin.grow_margin(state, 7, 2.0)


def test_big_volumes_run_the_tool_in_the_background_and_commit_on_poll(state):
    from tagcast.viewer.editor import label_tools

    lab = _file(state).copy()
    old = label_tools.BACKGROUND_VOXELS
    label_tools.BACKGROUND_VOXELS = 1000                   # the 48³ scene counts as big
    try:
        import threading

        gate = threading.Event()

        def slow(ids, _):                                   # waits until the test lets it go
            gate.wait(10)
            return editing.margin(ids, 1, 4.0, spacing=SPACING)   # compact ID 1 is value 3

        job = label_tools.apply(state, slow, "grow liver by 4 mm")
        assert isinstance(job, label_tools.LabelToolJob) and tools.busy(state)
        with pytest.raises(TagcastError, match="still running"):
            hollow.hollow_object(state, 7, 2.0)
        gate.set()
        assert job.wait(HANG_S)
        assert np.array_equal(_file(state), lab) and not state.history.undo_stack   # not yet
        tools.poll(state)
        assert np.array_equal(_file(state), editing.margin(lab, 3, 4.0, spacing=SPACING))
        assert len(state.history.undo_stack) == 1 and not tools.busy(state)
        assert isinstance(margin.grow_margin(state, 3, 4.0), label_tools.LabelToolJob)
        state.editor.options["job"].wait(HANG_S)
        tools.poll(state)
        undo_steps = len(state.history.undo_stack)
        assert undo_steps == 2
        # labels edited while it runs: the result is dropped, nothing changes
        before = _file(state).copy()
        job = hollow.hollow_object(state, 7, 2.0)
        job.wait(HANG_S)
        state.labels_changed(None)                          # as a paint stroke would
        tools.poll(state)
        assert "dropped" in state.status and np.array_equal(_file(state), before)
        gate.clear()
        job = label_tools.apply(state, slow, "grow liver by 4 mm")
        label_tools.cancel_job(state)
        gate.set()
        job.wait(HANG_S)
        tools.poll(state)
        assert "cancelled" in state.status and np.array_equal(_file(state), before)
        # a new object is made in the foreground, the background is for existing ones
        threshold.set_threshold(state, low=100, high=130)
        assert not isinstance(threshold.apply_threshold(state, 12), label_tools.LabelToolJob)
        assert 12 in state.object_values()
    finally:
        label_tools.BACKGROUND_VOXELS = old


def test_the_brush_masking_limits_every_tool_as_in_slicer(state):
    lab = _file(state).copy()
    data = state.volume.data
    margin.set_margin(state, mm=6.0, overwrite=True)
    es.set_brush(state, rule="empty")                         # "outside all objects"
    margin.grow_margin(state, 7)
    want = editing.margin(lab, 7, 6.0, spacing=SPACING, overwrite=True)
    assert np.array_equal(_file(state), np.where(lab == 0, want, lab))   # 3 keeps its voxels
    from tagcast.viewer.actions import undo

    undo.undo(state)
    es.set_brush(state, rule="everywhere", intensity_range=(30, 50))      # the body (40), not air
    margin.grow_margin(state, 7)
    ok = (data >= 30) & (data <= 50)
    assert np.array_equal(_file(state), np.where(ok, want, lab))
    undo.undo(state)
    es.set_brush(state, rule="over", over=3, intensity_range=None)   # only over the liver
    margin.grow_margin(state, 7)
    assert np.array_equal(_file(state), np.where(lab == 3, want, lab))


def test_paint_on_three_axial_slices_then_fill_between_them(tall_ui):
    """The Fill-between workflow: a new object painted as discs on axial slices 10, 15 and 20,
    then one click fills slices 11–19 (one undo step)."""
    from tagcast.viewer.editor import objects

    ui = tall_ui
    st = ui.state
    objects.create_object(st)
    value = st.editor.value
    tools.set_tool(st, "paint")
    es.set_brush(st, radius_mm=8.0)
    for k in (10, 15, 20):
        tools.paint_stroke(st, [(40, 40, k)], plane_axis=2)      # clear of the other objects
    drawn = _file(st) == value
    assert sorted(set(np.nonzero(drawn)[2])) == [10, 15, 20]
    steps = len(st.history.undo_stack)
    ui.click_widget("edit:tool:fill_between")
    ui.click_widget("edit:fill")
    filled = _file(st) == value
    assert len(st.history.undo_stack) == steps + 1, st.error
    assert sorted(set(np.nonzero(filled)[2])) == list(range(10, 21))
    for k in range(11, 20):                               # each slice a disc like the drawn ones
        assert abs(int(filled[:, :, k].sum()) - int(drawn[:, :, 10].sum())) <= 0.2 * drawn[:, :, 10].sum()


def test_stats_compute_and_export_buttons(tall_ui, tmp_path):
    ui = tall_ui
    st = ui.state
    ui.click_widget("edit:tool:statistics")
    ui.click_widget("edit:stats_compute")
    assert "statistics of 2 objects" in st.status, st.error
    out = tmp_path / "objects.csv"
    statistics.set_stats_path(st, str(out))
    ui.click_widget("edit:stats_export")
    assert out.exists(), st.error
    lines = out.read_text().splitlines()
    assert lines[0].startswith("value,name,voxels") and len(lines) == 3
