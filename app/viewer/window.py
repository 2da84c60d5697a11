"""The interactive window: glfw + moderngl + imgui-bundle's GLFW backend, and the event loop.

This is the ONE module that imports glfw and the ImGui platform backend.  Everything the user
sees is drawn by :class:`tagcast.viewer.frame.ViewerFrame` in the frame sequence of
:class:`tagcast.viewer.host.ViewerHost` (the same code the headless UI runs); this module only
owns the window, the GL context and the event wait:

* moderngl is attached to the glfw context (``moderngl.create_context()``); ``ctx.screen`` and
  the viewport are re-bound every frame, because the ImGui renderer changes GL state behind
  moderngl's back;
* ``ctx.error`` is read before the ImGui render: moderngl can leave a harmless pending GL error
  that PyOpenGL (used by the ImGui renderer) would turn into an exception;
* the imgui.ini file is disabled (no stray files in the user's folder);
* HiDPI: ImGui works in window units, GL in framebuffer pixels; the ratio is passed on;
* a minimised (0×0) window draws nothing and waits for events instead of spinning;
* files dropped on the window go to the File tab (:meth:`tagcast.viewer.tabs.file.FileTab.drop`),
  which reads them in the background one after another, with its progress bar and Cancel;
* ``frames``/``screenshot``/``stats`` run a fixed number of frames and exit (scripting, tests).
"""

from __future__ import annotations

import os

import glfw  # imported before imgui_bundle so the system glfw is the one used
import numpy as np
from tagcast.errors import TagcastError
from tagcast.model.state import ViewerState
from tagcast.viewer.frame import SETTLE_S, FrameClock, ViewerFrame
from tagcast.viewer.host import ViewerHost

NO_DISPLAY = ("no display available for the viewer; 'tagcast view … --frames N --screenshot "
              "OUT.png' draws it headless, 'tagcast render --demo -o demo.png' draws the 3D view")


def has_display() -> bool:
    """A quick check before trying glfw: is any display server named in the environment?"""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class ViewerWindow(ViewerHost):
    """A glfw window showing a :class:`ViewerState`."""

    def __init__(self, state: ViewerState, size=(1280, 800), title: str = "tagcast", *,
                 visible: bool = True):
        if not has_display():
            raise TagcastError(NO_DISPLAY)
        glfw.set_error_callback(lambda code, msg: None)  # failures are reported by return values
        if not glfw.init():
            raise TagcastError(NO_DISPLAY)
        glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
        glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
        glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
        glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)
        glfw.window_hint(glfw.VISIBLE, visible)
        glfw.window_hint(glfw.SCALE_TO_MONITOR, True)  # Windows/X11 HiDPI: a window of sensible size
        self.window = glfw.create_window(int(size[0]), int(size[1]), title, None, None)
        if not self.window:
            glfw.terminate()
            raise TagcastError("could not open an OpenGL 3.3 window on this display; "
                               "use 'tagcast render … -o out.png' for headless pictures")
        glfw.make_context_current(self.window)
        glfw.swap_interval(1)

        import moderngl
        from imgui_bundle import imgui
        from imgui_bundle.python_backends.glfw_backend import GlfwRenderer

        self.imgui = imgui
        self.ctx = moderngl.create_context()
        self.imgui_ctx = imgui.create_context()
        self._configure_imgui()
        self.impl = self.ui_renderer = _queued_renderer(GlfwRenderer)(self.window, self.input)
        self.ui_scale = self._apply_content_scale()
        self.state = state
        self.frame_ui = ViewerFrame(self.ctx, state)
        self.frame_ui.ui_scale = self.ui_scale
        self.clock = FrameClock()
        glfw.set_drop_callback(self.window, lambda _w, paths: self.drop_files(paths))
        self._closed = False

    def _apply_content_scale(self) -> float:
        """HiDPI.  Where the framebuffer is larger than the window (macOS, Wayland) ImGui already
        draws sharp at the right size through ``display_framebuffer_scale``.  Where window units
        are pixels but the monitor asks for a content scale (Windows, X11 with Xft.dpi), fonts and
        widgets are scaled by it, or they would be tiny."""
        (ww, _), (fw, _) = self.sizes()
        cx, _ = glfw.get_window_content_scale(self.window)
        fb_scale = fw / ww if ww else 1.0
        scale = float(cx) if cx > 1.01 and fb_scale < 1.01 else 1.0
        if scale != 1.0:
            style = self.imgui.get_style()
            style.scale_all_sizes(scale)
            style.font_scale_dpi = scale
        return scale

    # ---- one frame -------------------------------------------------------------------------------
    def sizes(self):
        """(window size in screen units, framebuffer size in pixels)."""
        return glfw.get_window_size(self.window), glfw.get_framebuffer_size(self.window)

    frame_sizes = sizes

    def frame(self) -> bool:
        """Poll events and draw one frame; False when the window should close."""
        st = self.state
        if glfw.window_should_close(self.window) or st.quit_requested:
            if self.may_close():
                return False
            glfw.set_window_should_close(self.window, False)   # unsaved work: the prompt asks
        self.clock.start()
        renders_before = self.frame_ui.renders
        # while dragging or with a job running we redraw continuously; otherwise wait for input
        busy = (st.interacting or self.frame_ui.panel.busy() or self.frame_ui.refining
                or self.frame_ui.slices_pending)
        glfw.poll_events() if busy or self.scripted else glfw.wait_events_timeout(0.1)
        # the idle wait's 0.1 s ticks bring the settled exact-normals frame (not in scripted runs)
        self.frame_ui.settle_s = None if self.scripted else SETTLE_S
        (ww, wh), (fw, fh) = self.sizes()
        if ww == 0 or wh == 0 or fw == 0 or fh == 0:  # minimised: nothing to draw, do not spin
            glfw.wait_events_timeout(0.05)
            self.clock.stop()
            return True
        self.impl.process_inputs()
        self.draw_frame((ww, wh), (fw / ww, fh / wh), (fw, fh))
        glfw.swap_buffers(self.window)
        self.clock.stop(dragging=st.interacting, rendered=self.frame_ui.renders > renders_before)
        return True

    step = frame

    def drop_files(self, paths) -> None:
        """The glfw drop callback: the File tab reads the files in the background (its poll)."""
        self.frame_ui.panel.tabs["File"].drop(paths)

    def _bind_target(self, fb_px) -> None:
        self.ctx.screen.use()
        self.ctx.viewport = (0, 0, int(fb_px[0]), int(fb_px[1]))

    def _read_rgb(self, fb_px) -> np.ndarray:
        w, h = int(fb_px[0]), int(fb_px[1])
        data = self.ctx.screen.read(viewport=(0, 0, w, h), components=3)
        return np.frombuffer(data, np.uint8).reshape(h, w, 3)[::-1]

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self.nothing_lost.closing(self.state)
        imgui = self.imgui
        _ = self.ctx.error  # a pending moderngl error would make PyOpenGL raise in shutdown()
        self.impl.shutdown()
        imgui.destroy_context(self.imgui_ctx)
        self.frame_ui.panel.release()
        self.frame_ui.release()
        self.ctx.release()
        glfw.destroy_window(self.window)
        glfw.terminate()


def _queued_renderer(base):
    """imgui-bundle's GLFW renderer whose input callbacks push into the host's
    :class:`~tagcast.viewer.input_queue.InputQueue` instead of ImGui's io (the queue hands a
    frame all its events and records every key press for the viewer's shortcuts)."""

    class QueuedGlfwRenderer(base):
        def __init__(self, window, queue):
            self.queue = queue
            super().__init__(window)

        def keyboard_callback(self, window, glfw_key, scancode, action, mods):
            key = self.key_map.get(glfw_key)
            if key is None:
                return
            down = action != glfw.RELEASE
            self.queue.key(key, down)
            imgui = self.queue.imgui
            for mod in ("ctrl", "shift", "alt", "super"):   # ImGui's extra modifier keys
                if key in (getattr(imgui.Key, f"left_{mod}"), getattr(imgui.Key, f"right_{mod}")):
                    self.queue.key(getattr(imgui.Key, f"mod_{mod}"), down)

        def char_callback(self, window, char):
            if 0 < char < 0x10000:
                self.queue.char(char)

        def mouse_callback(self, window, x, y):
            # the event's own place: glfw.get_cursor_pos reads where the pointer is *now*, so
            # every motion of one poll got the last one and a quick Scissors outline lost its
            # corners (a square came out a triangle under Xvfb)
            if glfw.get_window_attrib(self.window, glfw.FOCUSED):
                self.queue.mouse_pos(float(x), float(y))
            else:
                self.queue.mouse_pos(-1, -1)

        def mouse_button_callback(self, window, button, action, mods):
            self.queue.mouse_button(button, action == glfw.PRESS)

        def scroll_callback(self, window, x_offset, y_offset):
            self.queue.wheel(x_offset, y_offset)

    return QueuedGlfwRenderer
