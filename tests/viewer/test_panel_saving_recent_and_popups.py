"""Saving, recent files, the slice header, popups and Cancel in the panel, through the headless UI
(clicks, keys) as a user meets them (issue 13)."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import threading

import numpy as np
import pytest
from tagcast.model.state import ViewerState
from tagcast.viewer.actions import camera, scene, slices

from tests.viewer.opening import open_file
from tests.viewer.test_actions import synthetic_scene
from tests.waiting import HANG_S

SIZE = (800, 500)


@pytest.fixture
def ui(make_ui):
    return make_ui(SIZE)


def _open_tab(ui, name):
    ui.frame_ui.panel.tab = name
    ui.frame()
    ui.frame()


# ---- saving over a file: GUI words, and the switch is on screen ---------------------------------
def test_saving_over_a_file_says_what_to_tick_not_a_cli_option(ui, tmp_path):
    target = tmp_path / "table.json"
    target.write_text("keep me")
    panel = ui.frame_ui.panel
    panel.paths["lut"] = str(target)
    ui.click_widget("save_lut")
    assert ui.state.error and "--force" not in ui.state.error
    assert "overwrite" in ui.state.error and "table.json" in ui.state.error
    assert target.read_text() == "keep me"
    ui.click_widget("error_ok")
    x0, y0, x1, y1 = panel.rects["overwrite:lut"]
    assert y1 <= SIZE[1] and x1 <= SIZE[0]            # the switch is inside the window
    ui.click_widget("overwrite:lut")
    assert panel.force_overwrite
    ui.click_widget("save_lut")
    assert ui.state.error is None and "tagcast-lut" in target.read_text()


def test_the_overwrite_switch_of_the_segment_tab_is_on_screen(ui, tmp_path):
    _open_tab(ui, "Segment")
    x0, y0, x1, y1 = ui.frame_ui.panel.rects["overwrite:seg"]
    assert y1 <= SIZE[1], (y0, y1)
    # on the Save row, not below it
    assert abs((y0 + y1) / 2 - sum(ui.frame_ui.panel.rects["save_labels"][1::2]) / 2) < 4
    target = tmp_path / "seg.nii.gz"
    target.write_bytes(b"old")
    ui.frame_ui.panel.paths["save_labels"] = str(target)
    ui.click_widget("save_labels")
    assert "--force" not in ui.state.error and "overwrite" in ui.state.error
    assert target.read_bytes() == b"old"


# ---- slice header and slider show the same number -----------------------------------------------
def test_slice_header_and_plane_slider_show_the_same_number(ui):
    _open_tab(ui, "Slices")
    cur = ui.state.cursor.copy()
    cur[2] = 41
    slices.set_cursor(ui.state, cur)
    ui.frame()
    ui.frame()
    tab = ui.frame_ui.panel.tabs["Slices"]
    n = ui.state.volume.data.shape[2]
    assert ui.frame_ui.slice_headers["axial"] == f"axial {tab.plane_numbers['axial']}/{n}" == f"axial 42/{n}"
    ui.click_widget("plane:axial", at=(0.0, 0.5))     # drag the slider to its left end
    ui.frame()
    assert int(ui.state.cursor[2]) == 0
    assert ui.frame_ui.slice_headers["axial"] == f"axial 1/{n}" and tab.plane_numbers["axial"] == 1


# ---- the Segment tab forgets the previous volume's preview --------------------------------------
def test_opening_another_volume_drops_the_segment_preview(ui, monkeypatch):
    from tagcast.viewer.tabs import segment as seg_tab

    class Res:
        labels = np.ones((48, 48), np.int32)
        som_codebook = np.zeros((4, 4, 3), np.float32)

    monkeypatch.setattr("tagcast.viewer.segment_job.preview_slice", lambda *a, **k: Res())
    _open_tab(ui, "Segment")
    ui.click_widget("seg_preview")
    tab = ui.frame_ui.panel.tabs["Segment"]
    assert tab.preview is not None and tab.som_rgba is not None
    vol, labels, lut = synthetic_scene(32)
    scene.load_scene(ui.state, vol, labels, lut)
    ui.frame()
    assert tab.preview is None and tab.som_rgba is None
    assert seg_tab.SegmentTab is type(tab)


# ---- recent files --------------------------------------------------------------------------------
def test_recent_files_list_each_file_once_with_names_that_tell_them_apart(tmp_path):
    from tagcast.viewer.tabs.file import recent_entries

    for d in ("s01", "s02"):
        (tmp_path / d).mkdir()
        (tmp_path / d / "ct.nii.gz").write_bytes(b"x")
    os.symlink(tmp_path / "s01" / "ct.nii.gz", tmp_path / "link.nii.gz")
    paths = [str(tmp_path / "s01" / "ct.nii.gz"), str(tmp_path / "s02" / "ct.nii.gz"),
             str(tmp_path / "s01" / ".." / "s01" / "ct.nii.gz"), str(tmp_path / "link.nii.gz"), ""]
    shown = recent_entries(paths)
    assert [s for _, s in shown] == ["s01/ct.nii.gz", "s02/ct.nii.gz"]


def test_the_file_tab_shows_a_file_opened_twice_once(ui, tmp_path):
    from tagcast import io

    vol, labels, _ = synthetic_scene()
    io.write_labels(labels, tmp_path / "seg.nii.gz")
    os.symlink(tmp_path / "seg.nii.gz", tmp_path / "same.nii.gz")
    open_file(ui.state, tmp_path / "seg.nii.gz", "labels")
    open_file(ui.state, tmp_path / "same.nii.gz", "labels")
    _open_tab(ui, "File")
    tab = ui.frame_ui.panel.tabs["File"]
    assert len(tab.recent_shown) == 1
    assert "recent:0" in ui.frame_ui.panel.rects and "recent:1" not in ui.frame_ui.panel.rects


# ---- Escape closes the colour picker -------------------------------------------------------------
def _popup_open(ui):
    imgui = ui.imgui
    imgui.set_current_context(ui.imgui_ctx)
    return imgui.is_popup_open("", imgui.PopupFlags_.any_popup_id)


def test_escape_closes_the_colour_picker(ui):
    ui.click_widget("colour:3")
    ui.frame()
    assert _popup_open(ui)
    ui.key("escape")
    ui.frame()
    assert not _popup_open(ui)
    assert ui.state.error is None


# ---- the status line does not move the panel -----------------------------------------------------
def test_a_status_message_does_not_push_the_panel_down(ui):
    ui.frame()
    before = dict(ui.frame_ui.panel.rects)
    ui.state.status = "undo: opacity of 3 " + "and a long tail of words " * 20
    ui.frame()
    after = ui.frame_ui.panel.rects
    for name in ("filter", "visible:3", "alpha:7", "tab:Render"):
        assert after[name] == before[name], name
    shown = ui.frame_ui.panel.status_shown
    assert shown.startswith("undo: opacity of 3") and shown.endswith("...")   # the font has no '…'


def test_fit_text_cuts_with_an_ellipsis_to_the_width():
    from tagcast.viewer.panel import fit_text

    assert fit_text("short", 100, len) == "short"
    assert fit_text("abcdefghij", 5, len) == "ab..."
    assert fit_text("abcdefghij", 0, len) == ""


# ---- Cancel stays put and acts at once -----------------------------------------------------------
def test_cancel_stays_under_the_mouse_and_takes_effect_at_once(ui, monkeypatch):
    release = threading.Event()

    def slow_segment(image, progress=None, cancel=None, **kw):
        progress("k-means", 0.2)
        release.wait(10)                   # a long phase that checks cancel only at its end
        progress("merge", 0.5)

        class R:
            labels = np.zeros(image.shape, np.int32)
        return R()

    from tagcast.viewer import segment_job

    real = segment_job.SegmentJob

    def job_with_fake(*a, **k):
        return real(*a, segment_fn=slow_segment, **k)

    monkeypatch.setattr(segment_job, "SegmentJob", job_with_fake)
    _open_tab(ui, "Segment")
    panel = ui.frame_ui.panel
    cancel_before = panel.rects["seg_cancel"]
    ui.click_widget("seg_run")
    ui.frame()
    tab = panel.tabs["Segment"]
    assert tab.job.running and tab.job.snapshot()
    assert panel.rects["seg_cancel"] == cancel_before        # the bars did not move it
    labels_before = ui.state.labels
    ui.click_widget("seg_cancel")
    assert tab.cancel_requested                               # this frame, not at the phase's end
    assert not panel.busy() or tab.job.running
    release.set()
    tab.job.wait(HANG_S)
    ui.frame()
    ui.frame()
    assert ui.state.labels is labels_before                   # the cancelled run is not applied


# ---- picking on the demo: the kidney behind the faint skin ---------------------------------------
def test_clicking_a_kidney_behind_the_demo_skin_selects_the_kidney(gl_ctx, tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    from tagcast.assets.demo import load_demo
    from tagcast.viewer.headless_ui import HeadlessUI

    state = ViewerState()
    vol, labels, lut = load_demo(96)
    scene.load_scene(state, vol, labels, lut)
    camera.set_view(state, "posterior")              # the kidneys lie near the back
    ui = HeadlessUI(state, SIZE, ctx=gl_ctx)
    try:
        ui.frame()
        # where the kidneys are: the renderer's pick with everything but them hidden
        shown = {v: state.lut.entry(v).visible for v in state.object_values()}
        for v in shown:
            state.lut.entries[v].visible = v in (17, 18)
        state.lut.revision += 1
        ui.frame()
        r = ui.frame_ui.renderer
        rect = ui.frame_ui.view3d_rect
        hits = [(x, y) for y in range(0, int(rect.h), 6) for x in range(0, int(rect.w), 6)
                if r.pick(x, y) in (17, 18)]
        assert hits
        for v, vis in shown.items():
            state.lut.entries[v].visible = vis
        state.lut.revision += 1
        ui.frame()
        # skin (alpha 0.03), fat and muscle lie in front of every kidney pixel; the first object
        # met was skin everywhere — what is seen is the kidney, where no rib covers it
        seen = [(x, y) for x, y in hits if r.pick(x, y) in (17, 18)]
        assert len(seen) > 0.3 * len(hits), (len(seen), len(hits))
        assert 1 not in {r.pick(x, y) for x, y in hits}
        x, y = seen[len(seen) // 2]
        ui.click(rect.x + x, rect.y + y)
        assert state.selection & {17, 18}              # ... the click selects the kidney
        assert int(state.labels.ids[tuple(state.cursor)]) in (state.labels.compact_of(17),
                                                              state.labels.compact_of(18))
    finally:
        ui.release()
