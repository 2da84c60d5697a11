"""The whole viewer UI drawn headless into an EGL framebuffer — for tests, screenshots, benchmarks.

ImGui is drawn by imgui-bundle's programmable OpenGL renderer (PyOpenGL), which must talk to the
same EGL context as moderngl, so ``PYOPENGL_PLATFORM=egl`` is set before PyOpenGL is first
imported (this module does it; import it before anything imports ``OpenGL``).  The frame sequence
is :class:`tagcast.viewer.host.ViewerHost`'s, the same code the glfw window runs; only the event
source differs: tests push mouse and key events with :meth:`HeadlessUI.mouse`,
:meth:`HeadlessUI.click`, :meth:`HeadlessUI.drag`, :meth:`HeadlessUI.key`.  ``tagcast view
--frames N --screenshot OUT.png`` runs it when there is no display.

>>> ui = HeadlessUI(state, size=(960, 640))       # doctest: +SKIP
>>> rgba = ui.frame()                             # (640, 960, 4) uint8, row 0 at the top
"""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import numpy as np  # noqa: E402
from tagcast.errors import TagcastError  # noqa: E402
from tagcast.model.state import ViewerState  # noqa: E402
from tagcast.viewer.frame import FrameClock, ViewerFrame  # noqa: E402
from tagcast.viewer.host import ViewerHost  # noqa: E402

MAX_SIDE = 16384


def _check_size(size, fb_scale) -> tuple[int, int]:
    try:
        w, h = int(size[0]), int(size[1])
        scale = float(fb_scale)
    except (TypeError, ValueError, IndexError):
        raise TagcastError(f"headless UI size: expected (width, height), got {size!r}") from None
    if not (1 <= w <= MAX_SIDE and 1 <= h <= MAX_SIDE):
        raise TagcastError(f"headless UI size {w}x{h}: each side must be 1…{MAX_SIDE} pixels")
    if not (0.25 <= scale <= 4.0) or not (round(w * scale) <= MAX_SIDE and round(h * scale) <= MAX_SIDE):
        raise TagcastError(f"headless UI framebuffer scale {fb_scale!r}: use 0.25…4 with at most "
                           f"{MAX_SIDE} pixels per side")
    return w, h


def _pyopengl_sees(ctx) -> bool:
    """Whether PyOpenGL draws into ``ctx``: the version string it reads through the current
    context must be moderngl's.  A behaviour check, not a class name: PyOpenGL 4 renamed its
    platform classes, and what matters is only that ImGui's GL calls reach our EGL context."""
    from OpenGL import GL

    try:
        version = GL.glGetString(GL.GL_VERSION)
    except Exception:  # noqa: BLE001 - any failure means PyOpenGL is bound elsewhere
        return False
    return version is not None and version.decode(errors="replace") == ctx.info["GL_VERSION"]


class HeadlessUI(ViewerHost):
    """An offscreen viewer: an ImGui context + ViewerFrame + a framebuffer of ``size`` pixels."""

    def __init__(self, state: ViewerState, size=(960, 640), *, ctx=None, fb_scale: float = 1.0):
        import moderngl

        size = _check_size(size, fb_scale)
        self.fbo = None
        self.own_ctx = ctx is None
        try:
            self.ctx = ctx or moderngl.create_standalone_context(backend="egl")
        except Exception as err:  # noqa: BLE001
            raise TagcastError(f"no headless EGL OpenGL context: {err}") from None
        self._make_current()
        if not _pyopengl_sees(self.ctx):
            raise TagcastError("the headless UI needs PyOpenGL on EGL: set PYOPENGL_PLATFORM=egl "
                               "before anything imports OpenGL")
        from imgui_bundle import imgui
        from imgui_bundle.python_backends.opengl_backend_programmable import (
            ProgrammablePipelineRenderer,
        )

        self.imgui = imgui
        self.state = state
        self.size = (int(size[0]), int(size[1]))
        self.fb_scale = float(fb_scale)
        self.imgui_ctx = imgui.create_context()
        imgui.set_current_context(self.imgui_ctx)
        self.io = imgui.get_io()
        self._configure_imgui()
        self.io.display_size = imgui.ImVec2(*self.size)
        self.io.display_framebuffer_scale = imgui.ImVec2(self.fb_scale, self.fb_scale)
        self.renderer = self.ui_renderer = ProgrammablePipelineRenderer()
        fb = (round(self.size[0] * self.fb_scale), round(self.size[1] * self.fb_scale))
        self.fbo = self.ctx.simple_framebuffer(fb, components=4)
        self.frame_ui = ViewerFrame(self.ctx, state)
        self.clock = FrameClock()
        self.time = 0.0

    def _make_current(self) -> None:
        """Make our EGL context current (PyOpenGL draws into whatever context is current).

        Deliberately ``__enter__`` without ``__exit__``: on a standalone EGL context moderngl's
        ``__exit__`` restores the context that was current before — none — after which every GL
        call (reads included) silently does nothing.  A standalone context is expected to stay
        current, so we leave it so."""
        self.ctx.__enter__()

    # ---- events ------------------------------------------------------------------------------
    def mouse(self, x: float, y: float, button: int | None = None, down: bool | None = None) -> None:
        self.input.mouse_pos(x, y)
        if button is not None and down is not None:
            self.input.mouse_button(button, down)

    def wheel(self, dy: float) -> None:
        """One wheel event (a notch is 1); several before a frame all count in that frame."""
        self.input.wheel(0.0, dy)

    def click(self, x: float, y: float, button: int = 0) -> np.ndarray:
        """Move, press, release (three frames, as ImGui needs them); returns the last frame."""
        self.mouse(x, y)
        self.frame()
        self.mouse(x, y, button, True)
        self.frame()
        self.mouse(x, y, button, False)
        return self.frame()

    def drag(self, x0: float, y0: float, x1: float, y1: float, steps: int = 5, button: int = 0):
        """Press at (x0, y0), move in ``steps`` frames to (x1, y1), release."""
        self.mouse(x0, y0)
        self.frame()
        self.mouse(x0, y0, button, True)
        self.frame()
        for t in np.linspace(0, 1, steps + 1)[1:]:
            self.mouse(x0 + (x1 - x0) * t, y0 + (y1 - y0) * t)
            self.frame()
        self.mouse(x1, y1, button, False)
        return self.frame()

    def key(self, name: str, ctrl: bool = False) -> np.ndarray:
        """Press and release a key (imgui.Key attribute name, e.g. 'z', '_1', 'home')."""
        if ctrl:
            self.key_event("left_ctrl", True)
        self.key_event(name, True)
        self.frame()
        self.key_event(name, False)
        if ctrl:
            self.key_event("left_ctrl", False)
        return self.frame()

    def key_event(self, name: str, down: bool) -> None:
        """One key going down or up, as a window reports it (no frame drawn): ``'a'``, ``'_3'``,
        ``'left_ctrl'`` (which also sets ImGui's Ctrl modifier) …"""
        imgui = self.imgui
        self.input.key(getattr(imgui.Key, name), down)
        for side in ("left_", "right_"):
            for mod in ("ctrl", "shift", "alt", "super"):
                if name == side + mod:
                    self.input.key(getattr(imgui.Key, "mod_" + mod), down)

    def type_text(self, text: str, *, keys: bool = False) -> None:
        """Characters typed (no frame drawn); ``keys=True`` also sends each letter's or digit's
        key down and up around it, as a window does (``a↓ 'a' a↑``)."""
        for ch in text:
            key = f"_{ch}" if ch.isdigit() else ch.lower()
            has_key = keys and hasattr(self.imgui.Key, key)
            if has_key:
                self.key_event(key, True)
            self.input.char(ord(ch))
            if has_key:
                self.key_event(key, False)

    def click_widget(self, name: str, at=(0.5, 0.5)) -> np.ndarray:
        """Click a panel widget recorded in ``Panel.rects`` at fraction ``at`` of its rectangle
        (the centre by default), as laid out in a fresh frame."""
        self.frame()
        x0, y0, x1, y1 = self.frame_ui.panel.rects[name]
        return self.click(x0 + (x1 - x0) * at[0], y0 + (y1 - y0) * at[1])

    # ---- frames ------------------------------------------------------------------------------
    def frame(self, dt: float = 1 / 30) -> np.ndarray:
        """Draw one frame; returns the picture (H, W, 4) uint8, row 0 at the top."""
        self._make_current()
        imgui = self.imgui
        imgui.set_current_context(self.imgui_ctx)
        self.clock.start()
        renders_before = self.frame_ui.renders
        self.io.delta_time = dt
        self.time += dt
        self.io.display_size = imgui.ImVec2(*self.size)
        self.io.display_framebuffer_scale = imgui.ImVec2(self.fb_scale, self.fb_scale)
        self.draw_frame(self.size, (self.fb_scale, self.fb_scale), self.fbo.size)
        pixels = self.read()
        self.clock.stop(dragging=self.state.interacting, rendered=self.frame_ui.renders > renders_before)
        return pixels

    def step(self) -> bool:
        if self.state.quit_requested and self.may_close():
            return False
        self.frame()
        return True

    def frame_sizes(self):
        return self.size, self.fbo.size

    def _bind_target(self, fb_px) -> None:
        self.fbo.use()

    def _read_rgb(self, fb_px) -> np.ndarray:
        return self.read()[..., :3]

    def read(self) -> np.ndarray:
        w, h = self.fbo.size
        data = np.frombuffer(self.fbo.read(components=4), np.uint8).reshape(h, w, 4)
        return data[::-1].copy()

    def __enter__(self) -> "HeadlessUI":
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def close(self) -> None:
        self.release()

    def release(self) -> None:
        """Free the ImGui context and every GL object (the context too, if this UI made it)."""
        if self.fbo is None:
            return
        self.nothing_lost.closing(self.state)
        imgui = self.imgui
        imgui.set_current_context(self.imgui_ctx)
        self._make_current()
        _ = self.ctx.error
        self.renderer.shutdown()
        imgui.destroy_context(self.imgui_ctx)
        self.frame_ui.panel.release()
        self.frame_ui.release()
        from tagcast.renderer.context import release_framebuffer

        release_framebuffer(self.fbo)    # a live framebuffer stays bound for the next user
        self.fbo = None
        if self.own_ctx:
            self.ctx.release()
