"""The frame sequence shared by the glfw window and the headless EGL UI.

A host owns a GL context, an ImGui context and its renderer, and a :class:`ViewerFrame`.  Each
frame it runs the same steps, written once here:

1. ``imgui.new_frame()``;
2. :meth:`ViewerFrame.draw` — guarded: an exception inside it must not leave the ImGui frame
   open (the next ``new_frame`` would assert "Forgot to call Render()" and every later frame would
   fail).  ImGui's error recovery unwinds the windows, IDs and styles the frame left open, the
   error is shown in the viewer's error popup, and the viewer goes on;
3. ``imgui.render()``, bind and clear the host's target, draw the ImGui draw data into it;
4. save the screenshots asked for (F12, the panel's button, scripted runs).

:meth:`ViewerHost.run` is the scripted loop behind ``tagcast view --frames N --screenshot OUT.png
--stats S.json``: the glfw window with a display, the headless UI without one.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import sys
import time
import traceback

import numpy as np
from tagcast.errors import TagcastError
from tagcast.atomic import atomic_write_png, atomic_write_text
from tagcast.viewer.actions import camera
from tagcast.viewer.input_queue import InputQueue
from tagcast.viewer.close_prompt import NothingLost


def report_frame_error(state, err: BaseException) -> None:
    """A frame failed: say so in the viewer (and the traceback on stderr with TAGCAST_DEBUG)."""
    if isinstance(err, TagcastError):
        state.error = str(err)
        return
    state.error = (f"this frame failed ({type(err).__name__}: {err}); the viewer goes on — "
                   "rerun with --debug and report it if it repeats")
    if os.environ.get("TAGCAST_DEBUG"):
        traceback.print_exception(err, file=sys.stderr)


def _unbind_program() -> None:
    """No program current before the ImGui pass: its renderer restores the program it found, and
    one a renderer has released since (a new scene, an evicted cache entry) is no longer a valid
    name — restoring it raised GL_INVALID_VALUE in frames without a 3D view."""
    from OpenGL import GL

    GL.glUseProgram(0)


def seconds_since_launch() -> float | None:
    """Wall seconds since this process started (Linux: /proc), or None where that is unknown —
    what "the first frame within 5 s of launch" is measured with (``--stats``)."""
    try:
        with open("/proc/self/stat") as fh:
            start_ticks = int(fh.read().rsplit(")", 1)[1].split()[19])
        # the start time counts clock ticks since boot, as CLOCK_BOOTTIME does
        return round(time.clock_gettime(time.CLOCK_BOOTTIME) - start_ticks / os.sysconf("SC_CLK_TCK"), 3)
    except (OSError, ValueError, IndexError, AttributeError):
        return None


class ViewerHost:
    """Base of :class:`~tagcast.viewer.window.ViewerWindow` and
    :class:`~tagcast.viewer.headless_ui.HeadlessUI`.

    Subclasses set ``imgui``, ``imgui_ctx``, ``ctx``, ``state``, ``frame_ui``, ``clock`` and
    ``ui_renderer`` (the ImGui GL renderer), and implement :meth:`_bind_target` (make the
    framebuffer to draw into current and set the viewport) and :meth:`_read_rgb`."""

    scripted = False          # a fixed number of frames (errors writing outputs are fatal)
    simulate_drag = False     # scripted runs: from frame 1, orbit 6 px per frame as a drag does
    _nothing_lost: NothingLost | None = None

    @property
    def nothing_lost(self) -> NothingLost:
        """The close prompt and the autosave (:mod:`tagcast.viewer.close_prompt`)."""
        if self._nothing_lost is None:
            self._nothing_lost = NothingLost()
        return self._nothing_lost

    def may_close(self) -> bool:
        """Whether the viewer may close now: with unsaved work the prompt opens instead (and a
        quit request waits for its answer).  Scripted runs never ask."""
        if self.scripted or self.nothing_lost.may_close(self.state):
            return True
        self.state.quit_requested = False
        return False

    def _configure_imgui(self) -> None:
        """No imgui.ini in the user's folder; error recovery without asserts (see module doc)."""
        io = self.imgui.get_io()
        io.set_ini_filename("")
        io.config_error_recovery = True
        io.config_error_recovery_enable_assert = False
        # the window's and the headless UI's events go through our queue: a frame takes all of
        # them (ImGui's own trickling held typing back to one character a frame)
        io.config_input_trickle_event_queue = False
        self.input = InputQueue(self.imgui)

    # ---- one frame -----------------------------------------------------------------------------
    def draw_frame(self, size, fb_scale, fb_px) -> None:
        """Steps 1–4 of the module docstring for a window of ``size`` units, ``fb_px`` pixels."""
        imgui = self.imgui
        st = self.state
        if self.simulate_drag and self.clock.wall_ms:  # frame 0 is a normal full-quality one
            if not st.interacting:
                camera.begin_drag(st)
            camera.orbit(st, 6.0, 0.0)
        queue = getattr(self, "input", None)
        if queue is not None:            # this frame's events, and every key pressed since the last
            queue.deliver(imgui.get_io())
            self.frame_ui.key_presses = queue.take_presses()
            self.frame_ui.edit_mouse.path = queue.take_path()
        imgui.new_frame()
        recovery = imgui.internal.ErrorRecoveryState()
        imgui.internal.error_recovery_store_state(recovery)
        try:
            self.frame_ui.draw(size, fb_scale)
            if not self.scripted:   # a scripted picture shows the scene, not a Restore offer
                self.nothing_lost.poll(st)
                self.nothing_lost.draw(imgui, st, self.frame_ui.panel)
        except Exception as err:  # noqa: BLE001 - one bad frame must not take the viewer down
            imgui.internal.error_recovery_try_to_recover_state(recovery)
            report_frame_error(st, err)
        imgui.render()
        self._bind_target(fb_px)
        self.ctx.clear(*st.settings.background)
        _ = self.ctx.error  # moderngl may leave a harmless pending error; PyOpenGL would raise it
        _unbind_program()
        self.ui_renderer.render(imgui.get_draw_data())
        while st.screenshot_requests:
            self._save_screenshot(st.screenshot_requests.pop(0), fb_px)

    def _bind_target(self, fb_px) -> None:
        raise NotImplementedError

    def _read_rgb(self, fb_px) -> np.ndarray:
        """The target's pixels, (H, W, 3) uint8, row 0 at the top."""
        raise NotImplementedError

    def _save_screenshot(self, path, fb_px) -> None:
        """Save the whole window as PNG (default name: tagcast-<time>.png in the cwd)."""
        if path is None:
            path = time.strftime("tagcast-%Y%m%d-%H%M%S.png")
        try:
            atomic_write_png(path, self._read_rgb(fb_px), force=True)
        except (OSError, TagcastError) as err:
            if self.scripted:
                raise TagcastError(f"cannot write the screenshot {path}: {err}") from None
            self.state.error = f"cannot write the screenshot {path}: {err}"
            return
        self.state.status = f"screenshot saved: {path}"

    # ---- scripted runs -------------------------------------------------------------------------
    def frame_sizes(self):
        """(window size in units, framebuffer size in pixels) of the current frame."""
        raise NotImplementedError

    def step(self) -> bool:
        """One frame of the loop; False when the viewer should close."""
        raise NotImplementedError

    def run(self, frames: int | None = None, screenshot: str | None = None,
            stats: str | None = None) -> int:
        """The loop.  With ``frames`` it draws that many frames (``screenshot`` saves the last),
        writes ``stats`` JSON (per-frame wall and CPU ms) and returns; else it runs until closed."""
        self.scripted = frames is not None
        first_frame_s = None
        shot_is_new = bool(screenshot) and not os.path.exists(screenshot)
        try:
            n = 0
            while frames is None or n < frames:
                if frames is not None and n == frames - 1:
                    if screenshot:
                        self.state.screenshot_requests.append(screenshot)
                    if self.simulate_drag:  # the last frame refines, as when the mouse is released
                        self.simulate_drag = False
                        camera.end_drag(self.state)
                if not self.step():
                    break
                if n == 0:
                    first_frame_s = seconds_since_launch()
                n += 1
            if stats:
                summary = self.clock.summary()
                (ww, wh), (fw, fh) = self.frame_sizes()
                summary.update(first_frame_since_launch_s=first_frame_s,
                               refinement=self.frame_ui.refinement_text or None,
                               brick_cache=self.frame_ui.refiner.brick_cache_state(
                                   self.state, self.frame_ui.renderer))
                summary.update(window_size=[ww, wh], framebuffer_size=[fw, fh],
                               renderer=self.ctx.info.get("GL_RENDERER", ""),
                               host=type(self).__name__)
                try:
                    atomic_write_text(stats, json.dumps(summary, indent=1), force=True)
                except BaseException:   # all outputs or none: not the screenshot alone
                    if shot_is_new:
                        Path(screenshot).unlink(missing_ok=True)
                    raise
        finally:
            self.close()
        return 0

    def close(self) -> None:
        raise NotImplementedError
