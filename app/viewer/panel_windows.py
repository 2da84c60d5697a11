"""The panel's two small windows: **Screenshot** (the whole window, or the 3D view alone at a
chosen resolution) and **Keys and mouse** (the controls, in a window that stays open — the
``(?)`` tooltip vanishes when the mouse moves).  Opened from the panel's top row; F1 toggles the
help.  Saving goes through :meth:`tagcast.viewer.frame.ViewerFrame.save_3d_view` or the host's
screenshot queue; errors go to the error popup."""

from __future__ import annotations

from tagcast.viewer.actions import files
from tagcast.viewer.actions import popup as popup_actions
from tagcast.viewer.glyphs import on_screen

MAX_SIDE = 8192   # the 3D view alone: at most this many pixels per side


class PanelWindows:
    """Open/closed state and the typed fields of the two windows."""

    def __init__(self):
        self.help_open = False
        self.screenshot_open = False
        self.view_only = True
        self.size = [1920, 1080]
        self.path = "tagcast-view.png"
        self.last_saved: str | None = None

    def draw(self, imgui, st, panel, frame, help_text: str) -> None:
        if self.help_open:
            self._help(imgui, panel, help_text)
        if self.screenshot_open:
            self._screenshot(imgui, st, panel, frame)

    def _help(self, imgui, panel, help_text: str) -> None:
        imgui.set_next_window_size(imgui.ImVec2(560, 0), imgui.Cond_.first_use_ever)
        opened, self.help_open = imgui.begin("Keys and mouse", True,
                                             imgui.WindowFlags_.always_auto_resize)
        if opened:
            panel.rect(imgui, "help_window")
            imgui.push_text_wrap_pos(imgui.get_font_size() * 38)
            for line in help_text.split("\n\n"):
                imgui.text_wrapped(on_screen(" ".join(line.split())))
                imgui.spacing()
            imgui.pop_text_wrap_pos()
            if imgui.button("Close##help"):
                self.help_open = False
            panel.rect(imgui, "help_close")
        imgui.end()

    def _screenshot(self, imgui, st, panel, frame) -> None:
        opened, self.screenshot_open = imgui.begin("Screenshot", True, imgui.WindowFlags_.always_auto_resize)
        if opened:
            panel.rect(imgui, "screenshot_window")
            if imgui.radio_button("3D view only", self.view_only):
                self.view_only = True
            panel.rect(imgui, "shot:view")
            imgui.same_line()
            if imgui.radio_button("whole window", not self.view_only):
                self.view_only = False
            panel.rect(imgui, "shot:window")
            if self.view_only:
                imgui.set_next_item_width(160)
                _, self.size = imgui.input_int2("pixels (w, h)", self.size)
                panel.rect(imgui, "shot:size")
                v = frame.view3d_rect
                if imgui.small_button("as shown") and v.w >= 1 and v.h >= 1:
                    self.size = [int(round(v.w * frame.fb_scale[0])), int(round(v.h * frame.fb_scale[1]))]
                imgui.same_line()
                if imgui.small_button("x2") and v.w >= 1 and v.h >= 1:
                    self.size = [int(round(2 * v.w * frame.fb_scale[0])), int(round(2 * v.h * frame.fb_scale[1]))]
            imgui.set_next_item_width(260)
            _, self.path = imgui.input_text("file (.png)", self.path)
            panel.rect(imgui, "shot:path")
            panel.overwrite_checkbox(imgui, "shot")
            if imgui.button("Save##shot"):
                self.save(st, frame, force=panel.force_overwrite)
            panel.rect(imgui, "shot:save")
            if self.last_saved:
                imgui.same_line()
                imgui.text_disabled(f"saved {self.last_saved}")
        imgui.end()

    def save(self, st, frame, *, force: bool = False) -> None:
        """Save what the window is set to: the 3D view alone at ``size`` pixels, or the whole
        window (queued for the end of this frame, as F12 does)."""
        path = str(self.path).strip()
        self.last_saved = None      # "saved …" speaks of this attempt only, not an earlier one
        if not path.lower().endswith(".png"):
            st.error = f"{path or '(no name)'}: the screenshot must be a .png file"
            return
        try:
            files.refuse_overwrite(path, force)
        except Exception as err:  # noqa: BLE001 - TagcastError: shown in the error popup
            st.error = str(err)
            return
        if not self.view_only:
            st.screenshot_requests.append(path)
            self.last_saved = path
            return
        w, h = (int(v) for v in self.size)
        if not (1 <= w <= MAX_SIDE and 1 <= h <= MAX_SIDE):
            st.error = f"screenshot size {w}x{h}: each side must be 1…{MAX_SIDE} pixels"
            return
        if popup_actions.report(st, lambda _st: frame.save_3d_view(path, (w, h))) is not None:
            st.status = f"3D view saved: {path} ({w}x{h})"
            self.last_saved = path
