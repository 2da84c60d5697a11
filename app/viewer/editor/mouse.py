"""Mouse routing for the Segment editor: the frame hands left presses in the views to this.

With an Edit tool other than *navigate* (:func:`tagcast.viewer.editor.tools.takes_mouse`), a
left press and drag in a slice view goes to the active effect in that plane (a brush stroke,
an island click), and in the 3D view at the first visible voxel under the mouse
(:func:`pick_voxel_3d`).  Shift+left and the right/middle buttons stay the camera's; the wheel
still scrolls slices and zooms.  Errors (no object chosen, a grow preview waiting) go to the
error popup through :func:`tagcast.viewer.actions.popup.report`.
"""

from __future__ import annotations

import numpy as np
from tagcast.model import slices
from tagcast.model.state import ViewerState
from tagcast.viewer.actions import camera as camera_actions
from tagcast.viewer.actions import popup as popup_actions
from tagcast.viewer.editor import tools
from tagcast.viewer.editor.state import BACKGROUND_SEED
from tagcast.viewer.tabs.base import rgba_u32


class EditMouse:
    """Which view a held left button is painting in (``None``, a view name, or ``"3d"``)."""

    def __init__(self):
        self.view: str | None = None
        self.dragging = False          # this stroke switched the 3D view to drag quality
        # the pointer's places since the last frame, in order (the host's InputQueue): an
        # outline effect (Scissors) gets each of them, not only where the pointer is now
        self.path: list[tuple[float, float]] = []

    def _send(self, st, phase: str, ijk, plane_axis) -> None:
        # a label stroke re-renders the 3D view every frame: drag quality until the button is
        # let go (seeds do not change the 3D picture, so they leave the quality alone)
        if phase == "press":
            self.dragging = tools.current(st).redraws_3d
            if self.dragging:
                camera_actions.begin_drag(st)
            popup_actions.report(st, tools.press, ijk, plane_axis=plane_axis)
        elif phase == "move":
            popup_actions.report(st, tools.move, ijk, plane_axis=plane_axis)
        else:
            popup_actions.report(st, tools.end_stroke)
            if self.dragging:
                camera_actions.end_drag(st)
            self.dragging = False

    # ---- 3D view ---------------------------------------------------------------------------
    def view3d(self, imgui, st, rect, idle: bool) -> bool:
        """Handle the 3D view's left button when the editor owns it; True when it did."""
        io = imgui.get_io()
        mx, my = io.mouse_pos.x, io.mouse_pos.y
        if self.view is None:
            if not (idle and tools.takes_mouse(st) and not io.key_shift and rect.contains(mx, my)
                    and not io.want_capture_mouse and imgui.is_mouse_clicked(0)):
                return False
            self.view, phase = "3d", "press"
        elif self.view != "3d":
            return False
        elif imgui.is_mouse_down(0):
            phase = "move"
        else:
            self.view, phase = None, "release"
        outline = getattr(tools.current(st), "screen_outline", None)
        if outline is not None:   # an effect that draws in window pixels (Scissors)
            if phase != "press":  # the places passed since the last frame, then this one
                for x, y in self.path:
                    popup_actions.report(st, outline, "move", (x - rect.x, y - rect.y),
                                         (rect.w, rect.h))
            popup_actions.report(st, outline, phase, (mx - rect.x, my - rect.y), (rect.w, rect.h))
            tools.current(st).draw_screen_outline(imgui, st, rect)
            return True
        ijk = None if phase == "release" else pick_voxel_3d(st, mx - rect.x, my - rect.y,
                                                                       rect.w, rect.h)
        self._send(st, phase, ijk, None)
        if phase == "press" and ijk is None and not st.error:
            # a stroke in 3D lands on the first visible object's voxel: on a scan with no
            # object yet (only the CT shown as context) nothing is under the mouse — say so
            st.status = ("nothing to paint on under the mouse in 3D: a stroke there lands on "
                         "the first visible object; paint in a slice view")
        return True

    # ---- slice views -----------------------------------------------------------------------
    def slice_press(self, imgui, st, view: str, rect) -> bool:
        """A left click on a slice view's picture: start a stroke there; True when taken."""
        io = imgui.get_io()
        if self.view is not None or not tools.takes_mouse(st) or io.key_shift:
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
        if view in rects and hasattr(tools.current(st), "screen_outline"):
            # an outline effect: every place the pointer passed since the last frame
            rect = rects[view]
            for x, y in self.path:
                ijk = slice_voxel(st, view, (x - rect.x) / rect.w, (y - rect.y) / rect.h)
                self._send(st, "move", ijk, slices.fixed_axis(view))
        if imgui.is_mouse_down(0) and view in rects:
            self._send(st, "move", self._voxel(imgui, st, view, rects[view]), slices.fixed_axis(view))
        else:
            self.view = None
            self._send(st, "release", None, None)

    def draw_brush(self, imgui, st, rects: dict):
        """The brush's footprint (an ellipse of the radius in mm through the pixel spacing) around
        the mouse over a slice view, in the colour it paints (white for erase)."""
        ed = st.editor
        effect = tools.current(st) if tools.takes_mouse(st) else None
        if effect is None or not effect.brush:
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
            value = effect.brush_value(ed)
            if value is not None and value != BACKGROUND_SEED:
                colour = rgba_u32(st.entry(value).rgba[:3] + (1.0,))
            imgui.get_foreground_draw_list().add_ellipse(imgui.ImVec2(mx, my), imgui.ImVec2(rx, ry),
                                                         colour, 0.0, 32, 1.5)
            return view
        return None

    @staticmethod
    def _voxel(imgui, st, view, rect):
        io = imgui.get_io()
        return slice_voxel(st, view, (io.mouse_pos.x - rect.x) / rect.w,
                                   (io.mouse_pos.y - rect.y) / rect.h)


# ---- voxels under the mouse ---------------------------------------------------------------------
def slice_voxel(state: ViewerState, view: str, u: float, v: float):
    """The voxel under normalised (u, v) of a slice view's picture, or None outside it."""
    shape = state.volume.data.shape[:3]
    rc = slices.uv_to_pixel(view, float(u), float(v), shape)
    if rc is None:
        return None
    index = int(state.cursor[slices.fixed_axis(view)])
    return slices.slice_to_voxel(view, rc[0], rc[1], index, shape)


def pick_voxel_3d(state: ViewerState, x: float, y: float, width: float, height: float):
    """The first voxel of a visible object along the ray under (x, y) of the 3D view (window
    units, top-left origin), found on the CPU by stepping half a voxel; None when it hits none."""
    if state.volume is None or state.labels is None or width <= 0 or height <= 0:
        return None
    cam = state.camera
    m = cam.projection_matrix(width / height) @ cam.view_matrix()
    inv = np.linalg.inv(m)
    ndc = np.array([2 * x / width - 1, 1 - 2 * y / height])
    ends = []
    for z in (-1.0, 1.0):
        p = inv @ np.array([ndc[0], ndc[1], z, 1.0])
        ends.append(p[:3] / p[3])
    to_vox = np.linalg.inv(np.asarray(state.labels.affine, float))
    a, b = ((to_vox @ np.append(e, 1.0))[:3] for e in ends)
    shape = np.array(state.labels.ids.shape)
    # clip the segment to the render's clip box (the renderer's voxel bounds), step half a voxel
    box_lo = np.asarray(state.settings.clip_min, float) * shape - 0.5
    box_hi = np.asarray(state.settings.clip_max, float) * shape - 0.5
    t0, t1 = 0.0, 1.0
    d = b - a
    for ax in range(3):
        lo, hi = box_lo[ax], box_hi[ax]
        if abs(d[ax]) < 1e-12:
            if not lo <= a[ax] <= hi:
                return None
            continue
        ta, tb = sorted(((lo - a[ax]) / d[ax], (hi - a[ax]) / d[ax]))
        t0, t1 = max(t0, ta), min(t1, tb)
    if t0 >= t1:
        return None
    n = int(np.ceil((t1 - t0) * np.linalg.norm(d) * 2)) + 1
    pts = np.rint(a[None] + np.linspace(t0, t1, n)[:, None] * d[None]).astype(int)
    pts = np.clip(pts, 0, shape - 1)
    focus = state.lut.focus_array(state.labels.values)
    hit = focus[state.labels.ids[pts[:, 0], pts[:, 1], pts[:, 2]]]
    if not hit.any():
        return None
    return tuple(int(v) for v in pts[int(np.argmax(hit))])
