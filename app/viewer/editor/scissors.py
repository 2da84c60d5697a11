"""The Scissors effect: a freehand outline drawn with the left button in a slice view cuts the
objects inside (or outside) it — erase, or fill with the chosen object — through every slice
along the view's normal (Slicer's unlimited depth) or in the drawn slice only.  In the 3D view
the outline is drawn in window pixels and cuts every voxel whose centre the camera projects
inside it, at any depth (:func:`cut_through_camera`).  Letting go of the button applies: one
undo step."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from tagcast.errors import TagcastError
from tagcast.model import slices
from tagcast.model.state import Edit, ViewerState
from tagcast.segmentation.editing import scissors as scissors_op
from tagcast.segmentation.editing._scissors import OPERATIONS
from tagcast.viewer.editor import label_tools as lt
from tagcast.viewer.editor import rows
from tagcast.viewer.editor.state import EditorState, Tool, checked_choice, previewing

OP_LABELS = {"erase_inside": "erase inside", "erase_outside": "erase outside",
             "fill_inside": "fill inside", "fill_outside": "fill outside"}
OUTLINE_RGB = (255, 255, 255)


@dataclass
class ScissorsOptions:
    operation: str = "erase_inside"
    slice_only: bool = False
    every_object: bool = True      # erase: cut every object, not only the Edit tab's one
    axis: int | None = None        # the outline being drawn: its view's fixed axis …
    index: int = 0                 # … and slice
    points: list = field(default_factory=list)
    screen: list = field(default_factory=list)   # an outline drawn in the 3D view (pixels)


def set_scissors(state: ViewerState, *, operation=None, slice_only=None, every_object=None) -> None:
    """Erase/fill inside/outside, the drawn slice only or all slices, every object or the
    chosen one (erase)."""
    o = lt.options(state, Tool.SCISSORS, ScissorsOptions)
    if operation is not None:
        o.operation = checked_choice(operation, OPERATIONS, "scissors operation")
    if slice_only is not None:
        o.slice_only = bool(slice_only)
    if every_object is not None:
        o.every_object = bool(every_object)


def _target(state, o):
    """(erase value or None for every object, fill value or None)."""
    value = state.editor.value
    if o.operation.startswith("fill"):
        if value is None:
            raise TagcastError("choose the object to fill first (the Edit tab's object menu)")
        return None, value
    if o.every_object:
        return None, None
    return lt.object_id(state, value), None


def _run(state, o, description, **where) -> Edit | None:
    erase, fill = _target(state, o)
    if state.labels is None and fill is None:
        raise TagcastError("no labels to cut")
    outline = where.pop("outline")

    def op(ids, c):
        return scissors_op(ids, outline, value=c if fill is not None else erase,
                           operation=o.operation, **where)

    return lt.apply(state, op, description, new_value=fill)


def cut_in_slice(state: ViewerState, outline, axis: int, index: int | None = None) -> Edit | None:
    """Cut with ``outline`` — (N, 2) voxel indices along the two axes other than ``axis``, in
    order — through every slice along ``axis``, or slice ``index`` only: one undo step."""
    o = lt.options(state, Tool.SCISSORS, ScissorsOptions)
    where = "" if index is None else f" in slice {index + 1}"
    return _run(state, o, f"scissors: {OP_LABELS[o.operation]}{where}", outline=outline,
                axis=int(axis), index=index)


def camera_projection(state: ViewerState, width: float, height: float) -> np.ndarray:
    """Voxel (i, j, k, 1) → window pixels (x, y, w) of a 3D view ``width`` × ``height`` (top-left
    origin, the camera's projection × view × the labels' affine)."""
    cam = state.camera
    mvp = cam.projection_matrix(width / height) @ cam.view_matrix() @ np.asarray(state.labels.affine, float)
    to_px = np.array([[width / 2, 0, 0, width / 2], [0, -height / 2, 0, height / 2], [0, 0, 0, 1.0]])
    return to_px @ mvp


def cut_through_camera(state: ViewerState, points_px, width: float, height: float) -> Edit | None:
    """Cut with an outline drawn in the 3D view (window pixels, top-left origin): every voxel
    whose centre projects inside it, at any depth.  One undo step."""
    o = lt.options(state, Tool.SCISSORS, ScissorsOptions)
    if state.labels is None:
        raise TagcastError("no labels to cut")
    return _run(state, o, f"scissors: {OP_LABELS[o.operation]} through the 3D view",
                outline=np.asarray(points_px, float), projection=camera_projection(state, width, height))


def overlay_key(state: ViewerState) -> tuple:
    o = lt.options(state, Tool.SCISSORS, ScissorsOptions) if state.editor is not None else None
    return () if o is None or o.axis is None else (o.axis, o.index, len(o.points))


def decorate_slice(state: ViewerState, view: str, img: np.ndarray) -> np.ndarray:
    """The outline being drawn, in white, in the slice it is drawn in."""
    if not overlay_key(state):
        return img
    o = lt.options(state, Tool.SCISSORS, ScissorsOptions)
    if slices.fixed_axis(view) != o.axis or int(state.cursor[o.axis]) != o.index:
        return img
    shape = state.volume.data.shape[:3]
    for p in o.points:
        ijk = [0, 0, 0]
        a, b = slices.IN_PLANE[view]
        ijk[a], ijk[b], ijk[o.axis] = int(p[0]), int(p[1]), o.index
        r, c = slices.voxel_to_slice(view, ijk, shape)
        img[r, c, :3] = OUTLINE_RGB
    return img


class ScissorsEffect(lt.LabelToolEffect):
    """Scissors: press, drag the outline, let go to cut (slice views)."""

    tool = Tool.SCISSORS
    label = "Scissors"
    section = "scissors"
    redraws_3d = True
    takes_mouse = True

    def press(self, state: ViewerState, ijk, *, plane_axis: int | None) -> None:
        o = lt.options(state, self.tool, ScissorsOptions)
        if plane_axis is None:             # the 3D view draws through screen_outline
            o.axis, o.points = None, []
            return
        o.axis, o.index, o.points = int(plane_axis), int(ijk[plane_axis]), []
        self.move(state, ijk, plane_axis=plane_axis)

    def move(self, state: ViewerState, ijk, *, plane_axis: int | None) -> None:
        o = lt.options(state, self.tool, ScissorsOptions)
        if o.axis is None or ijk is None or plane_axis != o.axis:
            return
        a, b = (ax for ax in range(3) if ax != o.axis)
        p = (int(ijk[a]), int(ijk[b]))
        if not o.points or o.points[-1] != p:
            o.points.append(p)

    def screen_outline(self, state: ViewerState, phase: str, xy, size) -> Edit | None:
        """The 3D view's left button (window pixels in the view, top-left origin): press
        starts the outline, a drag adds to it, letting go cuts through the camera."""
        o = lt.options(state, self.tool, ScissorsOptions)
        if phase == "press":
            o.axis, o.screen = None, [tuple(map(float, xy))]
            return None
        if phase == "move":
            if o.screen and o.screen[-1] != tuple(map(float, xy)):
                o.screen.append(tuple(map(float, xy)))
            return None
        points, o.screen = o.screen, []
        if len(points) < 3:
            state.status = "scissors: draw a closed outline (at least three points)"
            return None
        return cut_through_camera(state, points, *size)

    def draw_screen_outline(self, imgui, state: ViewerState, rect) -> None:
        """The outline being drawn in the 3D view, as a white line."""
        pts = lt.options(state, self.tool, ScissorsOptions).screen
        if len(pts) > 1:
            draw = imgui.get_foreground_draw_list()
            for (x0, y0), (x1, y1) in zip(pts[:-1], pts[1:]):
                draw.add_line(imgui.ImVec2(rect.x + x0, rect.y + y0), imgui.ImVec2(rect.x + x1, rect.y + y1),
                              0xFFFFFFFF, 1.5)

    def release(self, state: ViewerState) -> Edit | None:
        o = lt.options(state, self.tool, ScissorsOptions)
        axis, points = o.axis, o.points
        o.axis, o.points = None, []
        if axis is None:
            return None
        if len(points) < 3:
            state.status = "scissors: draw a closed outline (at least three points)"
            return None
        return cut_in_slice(state, points, axis, o.index if o.slice_only else None)

    def draw_options(self, ui, imgui, st: ViewerState, ed: EditorState) -> None:
        o = lt.options(st, self.tool, ScissorsOptions)
        rows.choice(ui, imgui, st, "##scissors_op", OPERATIONS, o.operation,
                    [OP_LABELS[p] for p in OPERATIONS], "edit:scissors_op", set_scissors,
                    "operation", width=160)
        imgui.same_line()
        rows.switch(ui, imgui, st, "this slice only", o.slice_only, "edit:scissors_slice",
                    set_scissors, "slice_only")
        if o.operation.startswith("erase"):
            imgui.same_line()
            rows.switch(ui, imgui, st, "every object##scissors", o.every_object,
                        "edit:scissors_all", set_scissors, "every_object")
        imgui.begin_disabled(previewing(st))
        imgui.text_disabled("drag an outline in a slice view or the 3D view")
        imgui.end_disabled()
        self.draw_job(ui, imgui, st)
