"""The Fill between slices effect: an object drawn on a few slices becomes a 3D object by
morphological contour interpolation (:func:`tagcast.segmentation.editing.fill_between_slices`);
only background is filled.  One undo step."""

from __future__ import annotations

from dataclasses import dataclass

from tagcast.errors import TagcastError
from tagcast.model.state import ViewerState
from tagcast.segmentation.editing import fill_between_slices as fill_op
from tagcast.viewer.editor import label_tools as lt
from tagcast.viewer import disabled
from tagcast.viewer.editor import rows
from tagcast.viewer.editor.state import EditorState, Tool

AXES = (None, 0, 1, 2)
AXIS_LABELS = ("found per object", "x (sagittal slices)", "y (coronal slices)", "z (axial slices)")


@dataclass
class FillOptions:
    axis: int | None = None
    every_object: bool = False


def set_fill(state: ViewerState, *, axis=False, every_object=None) -> None:
    """The slice axis (None: the axis with the most empty slices inside each object) and
    whether every object is filled instead of the Edit tab's one."""
    o = lt.options(state, Tool.FILL_BETWEEN, FillOptions)
    if axis is not False:
        if axis not in AXES:
            raise TagcastError(f"fill axis {axis!r}: use 0, 1, 2 or None")
        o.axis = axis
    if every_object is not None:
        o.every_object = bool(every_object)


def fill_between(state: ViewerState, value=None):
    """Fill object ``value`` (or every object when that is set) between its drawn slices."""
    o = lt.options(state, Tool.FILL_BETWEEN, FillOptions)
    if state.labels is None:
        raise TagcastError("no labels: draw an object on a few slices first")
    targets = None if o.every_object else lt.object_id(state, value)
    what = "fill between slices" + ("" if targets is None else f" of {lt.name(state, value)}")
    return lt.apply(state, lambda ids, _: fill_op(ids, targets, axis=o.axis), what)


class FillBetweenEffect(lt.LabelToolEffect):
    """Fill between slices: the slice axis, one or every object, Fill."""

    tool = Tool.FILL_BETWEEN
    label = "Fill between"
    section = "fill between slices"

    def draw_options(self, ui, imgui, st: ViewerState, ed: EditorState) -> None:
        o = lt.options(st, self.tool, FillOptions)
        rows.choice(ui, imgui, st, "slices##fill", AXES, o.axis, AXIS_LABELS, "edit:fill_axis",
                    set_fill, "axis")
        rows.switch(ui, imgui, st, "every object##fill", o.every_object, "edit:fill_all",
                    set_fill, "every_object")
        imgui.same_line()
        why = (None if o.every_object and st.labels is not None else
               disabled.object_missing(st, ed, or_else="or tick 'every object'"))
        rows.apply_button(ui, imgui, st, "Fill between slices", "edit:fill", why, fill_between,
                          ed.value)
        self.draw_job(ui, imgui, st)
