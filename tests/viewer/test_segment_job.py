"""Segmentation in a background thread: progress per phase, cancel, result replaces labels (undo)."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import threading
import time

import numpy as np
from tagcast.model.state import ViewerState
from tagcast.viewer.actions import scene
from tagcast.viewer.actions import undo as undo_actions
from tagcast.viewer.segment_job import SegmentJob, preview_slice, som_image

from tests.viewer.test_actions import synthetic_scene
from tests.waiting import HANG_S


def _fake_segment(release: threading.Event):
    def fn(image, *, k, progress, cancel, **kw):
        progress("som", 0.5)
        progress("som", 1.0)
        progress("kmeans", 0.25)
        while not release.wait(0.01):
            if cancel():
                from tagcast.segmentation import Cancelled

                raise Cancelled("segmentation cancelled")
        progress("kmeans", 1.0)
        return type("R", (), {"labels": (image > 0).astype(np.uint8), "som_codebook": None})()
    return fn


def test_progress_is_reported_per_phase_while_the_caller_stays_free():
    release = threading.Event()
    job = SegmentJob(np.ones((4, 4, 4)), 2, segment_fn=_fake_segment(release)).start()
    t0 = time.monotonic()
    while len(job.snapshot()) < 2 and time.monotonic() - t0 < HANG_S:
        time.sleep(0.005)
    assert job.running and job.snapshot() == [("som", 1.0), ("kmeans", 0.25)]
    release.set()
    assert job.wait(HANG_S) and job.result is not None and not job.cancelled
    assert job.snapshot()[-1] == ("kmeans", 1.0)


def test_cancel_stops_the_run_without_a_result():
    job = SegmentJob(np.ones((4, 4, 4)), 2, segment_fn=_fake_segment(threading.Event())).start()
    time.sleep(0.05)
    job.cancel()
    assert job.wait(HANG_S)
    assert job.cancelled and job.result is None and job.error is None


def test_a_failing_backend_becomes_a_message():
    def boom(image, **kw):
        raise RuntimeError("out of cheese")
    job = SegmentJob(np.ones((2, 2, 2)), 2, segment_fn=boom).start()
    job.wait(HANG_S)
    assert "out of cheese" in job.error and job.result is None


def test_real_segmentation_of_the_synthetic_scene_replaces_labels_with_undo():
    state = ViewerState()
    scene.load_scene(state, *synthetic_scene())
    old = state.labels
    job = SegmentJob(state.volume.data.astype(np.float32), 3, spacing=state.volume.spacing).start()
    assert job.wait(HANG_S) and job.error is None, job.error
    names = [n for n, _ in job.snapshot()]
    assert "som" in names and "kmeans" in names
    from tagcast.model.labels import labels_from_array

    new = labels_from_array(job.result.labels, affine=state.volume.affine, spacing=state.volume.spacing)
    scene.replace_labels(state, new, description="segmentation")
    assert state.labels is new and new.n_ids >= 2
    # the bright ball (label 7 in the original) is mostly one non-anonymous object of the result
    ball_ids = new.ids[old.original() == 7]
    top = np.bincount(ball_ids).argmax()
    assert top != 0 and np.mean(ball_ids == top) > 0.9
    undo_actions.undo(state)
    assert state.labels is old


def test_preview_on_a_slice_and_the_som_picture():
    vol, _, _ = synthetic_scene()
    res = preview_slice(vol.data[:, :, 24].astype(np.float32), 3)
    assert res.labels.shape == (48, 48)
    img = som_image(res.som_codebook, size=64)
    assert img.shape[2] == 4 and img.shape[0] >= 64 - 8 and img[..., :3].max() == 255


def test_the_segment_tab_runs_in_the_background_and_shows_the_som(gl_ctx, tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    from tagcast.viewer.headless_ui import HeadlessUI

    state = ViewerState()
    scene.load_scene(state, *synthetic_scene())
    ui = HeadlessUI(state, (800, 500), ctx=gl_ctx)
    with ui:
        ui.frame_ui.panel.tab = "Segment"
        ui.frame()
        ui.frame()
        ui.click_widget("seg_preview")
        assert ui.frame_ui.panel.tabs["Segment"].preview is not None
        old = state.labels
        ui.click_widget("seg_run")
        t0 = time.monotonic()
        frames = 0
        while state.labels is old and time.monotonic() - t0 < HANG_S:
            ui.frame()
            frames += 1
        assert state.labels is not old, ui.frame_ui.panel.tabs["Segment"].job.error
        assert "segmentation" in state.status
        ui.frame()
        assert "som" in ui.frame_ui.panel.rects
        ui.key("z", ctrl=True)
        assert state.labels is old


def test_a_run_finishing_while_the_panel_is_hidden_still_replaces_the_labels(gl_ctx, tmp_path,
                                                                              monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    from tagcast.viewer.headless_ui import HeadlessUI

    state = ViewerState()
    scene.load_scene(state, *synthetic_scene())
    with HeadlessUI(state, (800, 500), ctx=gl_ctx) as ui:
        release = threading.Event()
        panel = ui.frame_ui.panel
        panel.tabs["Segment"].job = SegmentJob(state.volume.data, 2, segment_fn=_fake_segment(release)).start()
        state.panel_visible = False
        ui.frame()
        old = state.labels
        release.set()
        panel.tabs["Segment"].job.wait(HANG_S)
        ui.frame()
        assert state.labels is not old and state.object_values() == [1]
