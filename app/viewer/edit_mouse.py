"""Mouse routing for the Segment editor: the frame hands left presses in the views to this.

With an Edit tool other than *navigate* (:func:`tagcast.viewer.editing.takes_mouse`), a left
press and drag in a slice view paints a disc in that plane (or clicks an island), and in the
3D view a sphere at the first visible voxel under the mouse.  Shift+left and the right/middle
buttons stay the camera's; the wheel still scrolls slices and zooms.  Errors (no object chosen,
a grow preview waiting) go to the error popup through :func:`tagcast.viewer.actions.report`.
"""

from __future__ import annotations

from tagcast.model import slices
from tagcast.viewer import actions, editing


class EditMouse:
    """Which view a held left button is painting in (``None``, a view name, or ``"3d"``)."""

    def __init__(self):
        self.view: str | None = None
        self.dragging = False          # this stroke switched the 3D view to drag quality

    def _send(self, st, phase: str, ijk, plane_axis) -> None:
        # a label stroke re-renders the 3D view every frame: drag quality until the button is
        # let go (seeds do not change the 3D picture, so they leave the quality alone)
        if phase == "press":
            self.dragging = editing.editor(st).tool in ("paint", "erase")
            if self.dragging:
                actions.begin_drag(st)
            actions.report(st, editing.press, ijk, plane_axis=plane_axis)
        elif phase == "move":
            actions.report(st, editing.move, ijk, plane_axis=plane_axis)
        else:
            actions.report(st, editing.end_stroke)
            if self.dragging:
                actions.end_drag(st)
            self.dragging = False

    # ---- 3D view ---------------------------------------------------------------------------
    def view3d(self, imgui, st, rect, idle: bool) -> bool:
        """Handle the 3D view's left button when the editor owns it; True when it did."""
        io = imgui.get_io()
        mx, my = io.mouse_pos.x, io.mouse_pos.y
        if self.view is None:
            if not (idle and editing.takes_mouse(st) and not io.key_shift and rect.contains(mx, my)
                    and not io.want_capture_mouse and imgui.is_mouse_clicked(0)):
                return False
            self.view, phase = "3d", "press"
        elif self.view != "3d":
            return False
        elif imgui.is_mouse_down(0):
            phase = "move"
        else:
            self.view, phase = None, "release"
        ijk = None if phase == "release" else editing.pick_voxel_3d(st, mx - rect.x, my - rect.y,
                                                                       rect.w, rect.h)
        self._send(st, phase, ijk, None)
        return True

    # ---- slice views -----------------------------------------------------------------------
    def slice_press(self, imgui, st, view: str, rect) -> bool:
        """A left click on a slice view's picture: start a stroke there; True when taken."""
        io = imgui.get_io()
        if self.view is not None or not editing.takes_mouse(st) or io.key_shift:
            return False
        self.view = view
        self._send(st, "press", self._voxel(imgui, st, view, rect), slices.fixed_axis(view))
        return True

    def slice_follow(self, imgui, st, rects: dict) -> None:
        """Every frame after the slice views: draw the brush outline under the mouse, continue
        or end a stroke begun in one of them."""
        self.draw_brush(imgui, st, rects)
        if self.view is None or self.view == "3d":
            return
        view = self.view
        if imgui.is_mouse_down(0) and view in rects:
            self._send(st, "move", self._voxel(imgui, st, view, rects[view]), slices.fixed_axis(view))
        else:
            self.view = None
            self._send(st, "release", None, None)

    def draw_brush(self, imgui, st, rects: dict):
        """The brush's footprint (an ellipse of the radius in mm through the pixel spacing) around
        the mouse over a slice view, in the colour it paints (white for erase)."""
        ed = st.editor
        if not editing.takes_mouse(st) or ed.tool not in ("paint", "erase", "seeds"):
            return None
        io = imgui.get_io()
        mx, my = io.mouse_pos.x, io.mouse_pos.y
        for view, r in rects.items():
            if not r.contains(mx, my):
                continue
            a, b = slices.IN_PLANE[view]
            shape, spacing = st.volume.data.shape, st.volume.spacing
            rx = ed.radius_mm / spacing[a] * r.w / shape[a]
            ry = ed.radius_mm / spacing[b] * r.h / shape[b]
            colour = 0xFFFFFFFF
            value = ed.value if ed.tool == "paint" else (
                ed.seed_value if ed.tool == "seeds" and not ed.seed_erase else None)
            if value is not None and value != editing.BACKGROUND_SEED:
                from tagcast.viewer.tabs.base import rgba_u32

                colour = rgba_u32(st.entry(value).rgba[:3] + (1.0,))
            imgui.get_foreground_draw_list().add_ellipse(imgui.ImVec2(mx, my), imgui.ImVec2(rx, ry),
                                                         colour, 0.0, 32, 1.5)
            return view
        return None

    @staticmethod
    def _voxel(imgui, st, view, rect):
        io = imgui.get_io()
        return editing.slice_voxel(st, view, (io.mouse_pos.x - rect.x) / rect.w,
                                   (io.mouse_pos.y - rect.y) / rect.h)
