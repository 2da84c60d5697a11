"""The 3D view's settled frame: once the picture has rested ``settle_s`` on the frame's clock, a
picture shaded from the stored 2-byte membership normals is drawn once more with normals
computed in the shader (exact); any change goes back to the stored-normal frames.  The clock is
injected and frames are counted (``ViewerFrame.renders``) — no durations."""

from __future__ import annotations

import numpy as np
import pytest
from tagcast.viewer.actions import camera as camera_actions
from tagcast.viewer.actions import render_settings


class FakeClock:
    def __init__(self):
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


@pytest.fixture
def ui(make_ui):
    ui = make_ui((480, 320), shading=True)
    fu = ui.frame_ui
    fu.clock = FakeClock()
    fu.settle_s = 0.25               # (binary fractions: exact sums on the fake clock)
    fu.settle_max_ms = None          # the cost guard reads frame times: not in this test
    camera_actions.orbit(ui.state, 25, 10)   # a change at the fake clock's time
    ui.frame()
    return ui


def _pixels(ui) -> np.ndarray:
    return ui.frame_ui.view3d_pixels().copy()


def _idle(ui, seconds: float, frames: int = 1) -> int:
    """Idle frames ``seconds`` apart on the fake clock; returns how many raymarched."""
    fu = ui.frame_ui
    before = fu.renders
    for _ in range(frames):
        fu.clock.t += seconds
        ui.frame()
    return fu.renders - before


def _stored_picture(ui) -> np.ndarray:
    """This view drawn again with settling off: the stored-normal frame."""
    fu = ui.frame_ui
    settle, fu.settle_s, fu._key3d = fu.settle_s, None, None
    ui.frame()
    fu.settle_s = settle
    return _pixels(ui)


def test_the_settled_frame_is_the_computed_normals_picture_and_is_drawn_once(ui):
    fu, st = ui.frame_ui, ui.state
    stored = _pixels(ui)
    assert not fu.settled
    assert _idle(ui, 0.0625, 3) == 0 and not fu.settled      # 0.1875 s: not settled yet
    assert np.array_equal(_pixels(ui), stored)
    assert _idle(ui, 0.0625) == 1 and fu.settled             # 0.25 s: the exact frame, once
    exact = _pixels(ui)
    assert _idle(ui, 1.0, 6) == 0 and fu.settled             # no redraws after it
    # the stored codes move some shaded pixels: the test would see a stored frame left on screen
    assert (np.abs(exact.astype(int) - stored.astype(int)).max(-1) > 0).sum() > 20
    render_settings.set_setting(st, normals_from="membership_computed")
    ui.frame()
    assert np.array_equal(_pixels(ui), exact)                # = the Render tab's computed normals
    assert _idle(ui, 1.0, 3) == 0                            # nothing to settle there
    render_settings.set_setting(st, normals_from="membership")
    ui.frame()
    assert not fu.settled and np.array_equal(_pixels(ui), stored)


def test_a_camera_move_or_lut_edit_shows_the_stored_frame_until_it_settles_again(ui):
    fu, st = ui.frame_ui, ui.state
    assert _idle(ui, 0.5) == 1 and fu.settled
    programs = dict(fu.renderer._programs)      # the stored and the computed program
    camera_actions.orbit(st, 40, 0)
    ui.frame()
    assert not fu.settled
    moved = _pixels(ui)
    assert np.array_equal(moved, _stored_picture(ui))
    assert _idle(ui, 0.5) == 1 and fu.settled
    assert not np.array_equal(_pixels(ui), moved)
    st.lut.update(3, rgba=(0.2, 0.4, 1.0, 1.0))
    ui.frame()
    assert not fu.settled and np.array_equal(_pixels(ui), _stored_picture(ui))
    assert _idle(ui, 0.5) == 1 and fu.settled
    # taking turns compiles nothing again: both programs stay in the renderer's cache
    assert all(fu.renderer._programs.get(k) is p for k, p in programs.items())


def test_no_settled_frame_while_dragging(ui):
    fu, st = ui.frame_ui, ui.state
    camera_actions.begin_drag(st)
    for _ in range(4):          # a slow drag: the clock moves on, the camera every frame
        camera_actions.orbit(st, 5, 0)
        assert _idle(ui, 1.0) == 1 and not fu.settled
    assert _idle(ui, 1.0, 3) == 0 and not fu.settled        # held still, button down
    camera_actions.end_drag(st)
    assert _idle(ui, 0.0) == 1 and not fu.settled           # full quality, stored normals
    assert _idle(ui, 0.25) == 1 and fu.settled


def test_off_by_default_and_when_the_frame_would_cost_too_long(make_ui):
    ui = make_ui((320, 240), shading=True)
    fu = ui.frame_ui
    assert fu.settle_s is None                               # headless and scripted runs
    fu.clock = FakeClock()
    camera_actions.orbit(ui.state, 25, 10)
    ui.frame()
    assert _idle(ui, 1.0, 3) == 0
    fu.settle_s, fu.settle_max_ms = 0.25, 1e-6                # any frame's estimate is above
    assert _idle(ui, 1.0, 3) == 0 and not fu.settled
    fu.settle_max_ms = None
    assert _idle(ui, 1.0, 3) == 1 and fu.settled


def test_no_settled_frame_without_stored_normals(make_ui):
    ui = make_ui((320, 240), shading=False)                  # flat: no normals read at all
    fu = ui.frame_ui
    fu.clock, fu.settle_s, fu.settle_max_ms = FakeClock(), 0.25, None
    camera_actions.orbit(ui.state, 25, 10)
    ui.frame()
    assert _idle(ui, 1.0, 3) == 0 and not fu.settled


def _computed_render(frame) -> np.ndarray:
    """The frame's view rendered by its renderer with ``normals_from="membership_computed"``."""
    from tagcast.renderer.context import release_framebuffer

    st, (w, h) = frame.state, frame._tex3d.size
    tex = frame.ctx.texture((w, h), 4)
    fbo = frame.ctx.framebuffer(color_attachments=[tex])
    try:
        frame.renderer.render(fbo, (0, 0, w, h), st.camera, st.lut,
                              st.effective_settings().replace(normals_from="membership_computed"))
        return np.frombuffer(tex.read(), np.uint8).reshape(h, w, 4)[::-1].copy()
    finally:
        release_framebuffer(fbo)
        tex.release()


def test_the_brick_cache_view_settles_to_its_computed_normals_picture(gl_ctx, tmp_path):
    pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")
    from tagcast.scene_open import open_scene

    from tests.viewer.test_zoom_cache_viewer import BUDGET_MB, SIZE, _frame, _pump, _write

    path = _write(tmp_path / "img.ome.zarr", chunks=16)
    opened = open_scene(path, budget_mb=BUDGET_MB, quick_voxels=20_000, brick_cache=True)
    opened.refinement.options.update(brick=16)
    frame, st = _frame(gl_ctx, opened)
    try:
        frame.clock, frame.settle_s, frame.settle_max_ms = FakeClock(), 0.25, None
        _pump(frame)                                 # all wanted bricks resident, none pending
        assert frame.renderer.virtual is not None and not frame.refining
        stored, renders = frame.view3d_pixels().copy(), frame.renders
        frame.clock.t += 0.25
        frame.render_3d(SIZE)
        assert frame.renders == renders + 1 and frame.settled
        exact = frame.view3d_pixels().copy()
        assert not np.array_equal(exact, stored)
        for _ in range(3):
            frame.clock.t += 1.0
            frame.render_3d(SIZE)
        assert frame.renders == renders + 1                  # settled: no more raymarches
        assert np.array_equal(exact, _computed_render(frame))
    finally:
        frame.release()
