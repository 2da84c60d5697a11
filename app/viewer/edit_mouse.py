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

    def _send(self, st, phase: str, ijk, plane_axis) -> None:
        # a stroke re-renders the 3D view every frame: drag quality until the button is let go
        if phase == "press":
            actions.begin_drag(st)
            actions.report(st, editing.press, ijk, plane_axis=plane_axis)
        elif phase == "move":
            actions.report(st, editing.move, ijk, plane_axis=plane_axis)
        else:
            actions.report(st, editing.end_stroke)
            actions.end_drag(st)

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
        """Every frame after the slice views: continue or end a stroke begun in one of them."""
        if self.view is None or self.view == "3d":
            return
        view = self.view
        if imgui.is_mouse_down(0) and view in rects:
            self._send(st, "move", self._voxel(imgui, st, view, rects[view]), slices.fixed_axis(view))
        else:
            self.view = None
            self._send(st, "release", None, None)

    @staticmethod
    def _voxel(imgui, st, view, rect):
        io = imgui.get_io()
        return editing.slice_voxel(st, view, (io.mouse_pos.x - rect.x) / rect.w,
                                   (io.mouse_pos.y - rect.y) / rect.h)
