"""Property-based stress test of the viewer model: random actions, valid and invalid, with frames.

A hypothesis state machine drives :mod:`tagcast.viewer.actions` on a small labelled scene with
good and bad arguments (labels the volume lacks, label 0, colours out of range, NaN, huge
numbers, unknown views, out-of-range indices), replaces the labels, undoes and redoes, and draws
a headless frame through :class:`~tagcast.viewer.headless_ui.HeadlessUI` every few actions.  It
asserts what issue 14's stress test found broken:

* an action either works or raises :class:`~tagcast.errors.TagcastError` — nothing else;
* frames keep working after any rejected action (a frame never reports "this frame failed");
* undo-all restores the lookup table and the labels exactly, and redo-all comes back;
* GL objects (raymarch programs, slice textures) and the process's RSS stay bounded.

Sized for CI: 8 examples of 40 steps, about 20 s on two llvmpipe cores, the same examples every
run.  For a longer local run: ``TAGCAST_STATEFUL_EXAMPLES=200`` (more examples),
``TAGCAST_STATEFUL_RANDOM=1`` (new ones each run), ``TAGCAST_STATEFUL_NOSHRINK=1`` (report the
first failure without shrinking it).
"""

from __future__ import annotations

import math
import os
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.stateful import (
    RuleBasedStateMachine,
    initialize,
    invariant,
    rule,
    run_state_machine_as_test,
)
from tagcast.errors import TagcastError
from tagcast.model.labels import labels_from_array
from tagcast.model.lut import LookupTable
from tagcast.model.state import History, ViewerState
from tagcast.model.volume import Volume
from tagcast.viewer.actions import camera as camera_actions
from tagcast.viewer.actions import files as files_actions
from tagcast.viewer.actions import keys as keys_actions
from tagcast.viewer.actions import lut, render_settings
from tagcast.viewer.actions import scene as scene_actions
from tagcast.viewer.actions import selection as selection_actions
from tagcast.viewer.actions import slices as slices_actions
from tagcast.viewer.actions import undo as undo_actions

N = 20                      # scene grid: 20³ keeps a frame near 50 ms on llvmpipe
FRAME_EVERY = 5             # a headless frame after every 5th action
UI_SIZE = (480, 320)
RSS_GROWTH_LIMIT = 200 * 2**20
TEXTURE_LIMIT = 12          # the renderer's named textures (volume, IDs, LUT, TF, bricks, ...)
PROGRAM_LIMIT = 32          # compiled raymarch variants alive at once (~2 MB each on llvmpipe)

PRESENT = (3, 7, 12)
LABEL_ARGS = st.sampled_from([3, 7, 12, 99, 0, -4, 2**40, 1.5, "7", None, True])
NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                    st.integers(-10**30, 10**30), st.sampled_from(["x", None, (1, 2)]))
UNIT = st.one_of(st.floats(0, 1), st.floats(allow_nan=True, allow_infinity=True), st.just("red"))
VIEWS = st.sampled_from(["axial", "coronal", "sagittal", "oblique", "", None])
KEYS = st.sampled_from(["1", "3", "6", "a", "c", "home", "tab", "h", "z", "y", "q", "escape"])


def _scene():
    i, j, k = np.meshgrid(*[np.arange(N)] * 3, indexing="ij")
    data = (100.0 * np.exp(-((i - N / 2) ** 2 + (j - N / 2) ** 2) / (0.2 * N * N))).astype(np.float32)
    lab = np.zeros((N, N, N), np.int32)
    lab[3:9, 4:12, 5:15] = 3
    lab[((i - 13) ** 2 + (j - 12) ** 2 + (k - 10) ** 2) < 16] = 7
    lab[10:18, 2:6, 2:8] = 12
    affine = np.diag([1.5, 1.5, 2.0, 1.0])
    vol = Volume(data, (1.5, 1.5, 2.0), affine)
    labels = labels_from_array(lab, affine=affine, spacing=(1.5, 1.5, 2.0))
    return vol, labels, LookupTable.for_values(labels.values, {3: "box", 7: "ball", 12: "slab"})


def _rss() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _lut_state(st_: ViewerState):
    return {v: replace(e) for v, e in st_.lut.entries.items()}


class ViewerMachine(RuleBasedStateMachine):
    """One viewer session per example; ``gl_ctx`` is set by the test function."""

    gl_ctx = None

    @initialize()
    def open_scene(self):
        from tagcast.viewer.headless_ui import HeadlessUI

        self.state = ViewerState()
        # the test undoes everything it did: keep every step (the byte bound is tested elsewhere)
        self.state.history = History(limit=10_000, max_bytes=2**40)
        scene_actions.load_scene(self.state, *_scene())
        self.ui = HeadlessUI(self.state, UI_SIZE, ctx=self.gl_ctx)
        self.actions_done = 0
        self.rejected = 0
        self.frames = 0
        self.base_lut = _lut_state(self.state)
        self.base_labels = self.state.labels
        self._frame()
        self.rss0 = _rss()

    def teardown(self):
        ui = getattr(self, "ui", None)
        if ui is not None:
            ui.release()

    # ---- helpers -----------------------------------------------------------------------------
    def _do(self, fn, *args, **kw):
        """Run an action: it works or raises TagcastError; anything else fails the test."""
        try:
            fn(self.state, *args, **kw)
        except TagcastError:
            self.rejected += 1
        self.actions_done += 1
        if self.actions_done % FRAME_EVERY == 0:
            self._frame()

    def _frame(self):
        self.state.error = None
        rgba = self.ui.frame()
        self.frames += 1
        assert rgba.shape == (UI_SIZE[1], UI_SIZE[0], 4)
        err = self.state.error or ""
        assert not err.startswith("this frame failed"), err
        fr = self.ui.frame_ui
        if fr.renderer is not None:
            assert len(fr.renderer._programs) <= min(fr.renderer.MAX_PROGRAMS, PROGRAM_LIMIT)
            assert len(fr.renderer._vaos) == len(fr.renderer._programs)
            assert len(fr.renderer.textures.tex) <= TEXTURE_LIMIT
        assert len(fr._slice_tex) <= 3

    # ---- LUT edits ---------------------------------------------------------------------------
    @rule(value=LABEL_ARGS, rgba=st.tuples(UNIT, UNIT, UNIT) | st.tuples(UNIT, UNIT, UNIT, UNIT))
    def set_colour(self, value, rgba):
        self._do(lut.set_colour, value, rgba)

    @rule(value=LABEL_ARGS, alpha=UNIT)
    def set_opacity(self, value, alpha):
        self._do(lut.set_opacity, value, alpha)

    @rule(value=LABEL_ARGS, visible=st.booleans())
    def set_visible(self, value, visible):
        self._do(lut.set_visible, value, visible)

    @rule(value=LABEL_ARGS, mode=st.sampled_from(["dvr", "mip", "iso", "contour", "glow", ""]))
    def set_mode(self, value, mode):
        self._do(lut.set_mode, value, mode)

    @rule(value=LABEL_ARGS, ramp=st.one_of(st.none(), st.tuples(NUMBERS, NUMBERS), st.just((1, 2, 3))))
    def set_ramp(self, value, ramp):
        self._do(lut.set_ramp, value, ramp)

    @rule(value=LABEL_ARGS, name=st.text(max_size=12))
    def rename(self, value, name):
        self._do(lut.rename, value, name)

    @rule(value=LABEL_ARGS)
    def solo(self, value):
        self._do(lut.solo, value)

    @rule(which=st.sampled_from([lut.focus_all, lut.focus_none, lut.focus_invert]),
          text=st.sampled_from(["", "b", "7", "zzz"]))
    def focus_bulk(self, which, text):
        self._do(lut.set_filter, text)
        self._do(which)

    @rule(name=st.sampled_from(["demo", "figure17", "totalseg", "nope"]))
    def lut_preset(self, name):
        self._do(files_actions.apply_lut_preset, name)

    @rule()
    def seal(self):
        self._do(lut.seal)

    # ---- selection and keys ------------------------------------------------------------------
    @rule(value=LABEL_ARGS, add=st.booleans())
    def select(self, value, add):
        self._do(selection_actions.select, value, add=add)

    @rule(name=KEYS, ctrl=st.booleans(), shift=st.booleans())
    def key(self, name, ctrl, shift):
        self._do(keys_actions.key, name, ctrl=ctrl, shift=shift)

    # ---- camera, slices, render settings -------------------------------------------------------
    @rule(dx=NUMBERS, dy=NUMBERS)
    def orbit(self, dx, dy):
        self._do(camera_actions.orbit, dx, dy)

    @rule(dx=NUMBERS, dy=NUMBERS, h=NUMBERS)
    def pan(self, dx, dy, h):
        self._do(camera_actions.pan, dx, dy, h)

    @rule(steps=NUMBERS)
    def zoom(self, steps):
        self._do(camera_actions.zoom, steps)

    @rule(ijk=st.one_of(st.tuples(NUMBERS, NUMBERS, NUMBERS), st.just((1, 2)), st.just("abc")))
    def set_cursor(self, ijk):
        self._do(slices_actions.set_cursor, ijk)

    @rule(view=VIEWS, steps=NUMBERS)
    def scroll_slice(self, view, steps):
        self._do(slices_actions.scroll_slice, view, steps)

    @rule(view=VIEWS, u=NUMBERS, v=NUMBERS, add=st.booleans())
    def pick_slice(self, view, u, v, add):
        self._do(slices_actions.pick_slice, view, u, v, add=add)

    @rule(window=NUMBERS, level=NUMBERS)
    def window_level(self, window, level):
        self._do(slices_actions.set_window_level, window, level)

    @rule(change=st.sampled_from([
        {"mode": "baseline"}, {"mode": "nearest"}, {"mode": "snap"}, {"mode": "membership"},
        {"mode": "rgba"}, {"mode": "bogus"}, {"shading": False}, {"shading": True},
        {"context": True}, {"context": False}, {"skip": False}, {"cost_view": True},
        {"cost_view": False}, {"normals_from": "intensity"}, {"step": 0.0}, {"step": 2.0},
        {"step": float("nan")}, {"transfer_function": None}, {"transfer_function": []},
        {"clip_min": (0.5, 0.0, 0.0)}, {"clip_min": (1.0, 0.0, 0.0)}, {"clip_min": (0.0, 0.0, 0.0)},
        {"background": (0.1, 0.2, 0.3)}, {"background": (2.0, 0, 0)}, {"resolution_scale": 0.3},
        {"resolution_scale": 1.0}, {"nonexistent": 1}]))
    def set_setting(self, change):
        self._do(render_settings.set_setting, **change)

    @rule()
    def default_transfer_function(self):
        self._do(render_settings.set_setting, transfer_function=None)   # the RenderSettings default

    @rule(index=st.one_of(st.integers(-12, 12), st.just(1.0)), point=st.tuples(NUMBERS, UNIT, UNIT, UNIT, UNIT))
    def set_tf_point(self, index, point):
        self._do(render_settings.set_tf_point, index, point)

    @rule(value=NUMBERS)
    def add_tf_point(self, value):
        self._do(render_settings.add_tf_point, value)

    @rule(index=st.integers(-12, 12))
    def remove_tf_point(self, index):
        self._do(render_settings.remove_tf_point, index)

    @rule(bins=st.one_of(st.integers(-2, 300), st.just(2.5)))
    def histogram(self, bins):
        self._do(lambda s, b: render_settings.intensity_histogram(s.volume, b), bins)

    # ---- the mouse over the 3D view and the slice strip (never the panel: its buttons open
    # dialogs, write files and start segmentation jobs) ------------------------------------------
    def _main_area(self, fx, fy):
        from tagcast.viewer.frame import layout

        rects = layout(*UI_SIZE, panel_visible=self.state.panel_visible,
                       show_slices=self.state.show_slices)
        v, sl = rects["view3d"], rects["slices"]
        w = max(v.w, 1.0)
        return fx * (w - 1), fy * (v.h + sl.h - 1)

    def _ui(self, fn, *args, **kw):
        self.state.error = None
        fn(*args, **kw)
        self.frames += 1
        err = self.state.error or ""
        assert not err.startswith("this frame failed"), err

    @rule(fx=st.floats(0, 1), fy=st.floats(0, 1), button=st.sampled_from([0, 1]))
    def mouse_click(self, fx, fy, button):
        self._ui(self.ui.click, *self._main_area(fx, fy), button=button)

    @rule(a=st.tuples(st.floats(0, 1), st.floats(0, 1)), b=st.tuples(st.floats(0, 1), st.floats(0, 1)),
          button=st.sampled_from([0, 1]))
    def mouse_drag(self, a, b, button):
        self._ui(self.ui.drag, *self._main_area(*a), *self._main_area(*b), steps=3, button=button)

    @rule(fx=st.floats(0, 1), fy=st.floats(0, 1), dy=st.sampled_from([-3.0, -1.0, 1.0, 40.0]))
    def mouse_wheel(self, fx, fy, dy):
        self.ui.mouse(*self._main_area(fx, fy))
        self.ui.wheel(dy)
        self._ui(self.ui.frame)

    # ---- label replacements, undo / redo -------------------------------------------------------
    @rule(old=st.sampled_from(PRESENT), new=st.sampled_from([0, 5, 7, 300, 70000]))
    def replace_labels(self, old, new):
        base = self.state.labels.original().astype(np.int64)
        lab = np.where(base == old, new, base)
        if not lab.any():
            lab[0, 0, 0] = 1
        self._do(scene_actions.replace_labels, labels_from_array(lab, affine=self.state.volume.affine,
                                                           spacing=self.state.volume.spacing))

    @rule()
    def replace_labels_wrong_grid(self):
        lab = labels_from_array(np.ones((N, N, N - 1), np.uint8), affine=np.eye(4), spacing=(1, 1, 1))
        self._do(scene_actions.replace_labels, lab)

    @rule()
    def undo(self):
        self._do(undo_actions.undo)

    @rule()
    def redo(self):
        self._do(undo_actions.redo)

    @rule()
    def undo_all_restores_exactly_and_redo_comes_back(self):
        st_ = self.state
        lut_now, labels_now = _lut_state(st_), st_.labels
        done = len(st_.history.undo_stack)   # redo only these: steps undone earlier stay undone
        while undo_actions.undo(st_):
            pass
        assert st_.labels is self.base_labels
        assert _lut_state(st_) == self.base_lut
        for _ in range(done):
            assert undo_actions.redo(st_)
        assert st_.labels is labels_now
        assert _lut_state(st_) == lut_now
        self._frame()

    # ---- bounds --------------------------------------------------------------------------------
    @invariant()
    def cursor_and_camera_stay_finite(self):
        if not hasattr(self, "state"):
            return
        st_ = self.state
        assert st_.cursor.shape == (3,) and np.all(st_.cursor >= 0)
        assert np.all(st_.cursor < np.array(st_.volume.data.shape))
        cam = st_.camera
        assert all(math.isfinite(x) for x in (cam.azimuth, cam.elevation, cam.zoom, *cam.pan, *cam.target))
        assert math.isfinite(st_.window) and math.isfinite(st_.level)

    @invariant()
    def rss_stays_bounded(self):
        if hasattr(self, "rss0") and self.frames and self.frames % 4 == 0:
            assert _rss() - self.rss0 < RSS_GROWTH_LIMIT


def _phases():
    from hypothesis import Phase

    if os.environ.get("TAGCAST_STATEFUL_NOSHRINK"):
        return [Phase.explicit, Phase.reuse, Phase.generate]
    return list(Phase)


def test_viewer_model_survives_random_actions_with_frames(gl_ctx):
    pytest.importorskip("imgui_bundle")
    ViewerMachine.gl_ctx = gl_ctx
    examples = int(os.environ.get("TAGCAST_STATEFUL_EXAMPLES", "8"))
    run_state_machine_as_test(ViewerMachine, settings=settings(
        max_examples=examples, stateful_step_count=40, deadline=None,
        derandomize=not os.environ.get("TAGCAST_STATEFUL_RANDOM"),
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
        database=None, phases=_phases()))


def test_frames_of_an_empty_viewer_and_of_the_default_transfer_function(gl_ctx):
    """HeadlessUI(ViewerState()).frame() with no scene raised TypeError in _settings_key on
    every frame (transfer_function=None, the RenderSettings default); so did a scene whose
    settings were reset to it."""
    pytest.importorskip("imgui_bundle")
    from tagcast.viewer.headless_ui import HeadlessUI

    empty = ViewerState()
    # its own context: on the shared one, a program an earlier test released may still be the
    # current program, and with no 3D view nothing binds a live one before ImGui restores it
    # (GL_INVALID_VALUE in the ImGui backend; reported to the host's owner)
    with HeadlessUI(empty, (320, 200)) as ui:
        for _ in range(3):
            rgba = ui.frame()
            assert empty.error is None and rgba.shape == (200, 320, 4)
    st_ = ViewerState()
    scene_actions.load_scene(st_, *_scene())
    st_.settings = st_.settings.replace(transfer_function=None, context=True)
    with HeadlessUI(st_, (320, 200), ctx=gl_ctx) as ui:
        first = ui.frame()
        assert st_.error is None
        assert ui.frame_ui.renders == 1
        # the 3D view (left of the panel) drew the scene: not a uniform background
        view = first[: 130, : 100, :3].reshape(-1, 3)
        assert len(np.unique(view, axis=0)) > 1
