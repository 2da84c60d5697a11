"""The Margin effect: grow or shrink the chosen object by a distance in mm (a Euclidean distance
transform on the voxel grid, so anisotropic voxels grow by the same mm in every direction);
growing takes background only, unless "over other objects" is ticked.  One undo step."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tagcast.errors import TagcastError
from tagcast.model.state import ViewerState
from tagcast.segmentation.editing import margin as margin_op
from tagcast.viewer.actions import popup
from tagcast.viewer.editor import label_tools as lt
from tagcast.viewer.editor.state import EditorState, Tool, previewing


@dataclass
class MarginOptions:
    mm: float = 3.0
    overwrite: bool = False


def set_margin(state: ViewerState, *, mm=None, overwrite=None) -> None:
    """The margin in mm (> 0; Grow adds it, Shrink takes it away) and whether growing may take
    other objects' voxels."""
    o = lt.options(state, Tool.MARGIN, MarginOptions)
    if mm is not None:
        d = float(mm)
        if not np.isfinite(d) or d <= 0 or d > 1000:
            raise TagcastError(f"margin {mm!r} mm: expected a number above 0 and up to 1000")
        o.mm = d
    if overwrite is not None:
        o.overwrite = bool(overwrite)


def grow_margin(state: ViewerState, value, mm: float | None = None):
    """Grow object ``value`` by ``mm`` (default the set margin; negative shrinks): one undo step."""
    o = lt.options(state, Tool.MARGIN, MarginOptions)
    d = o.mm if mm is None else float(mm)
    c = lt.object_id(state, value)
    spacing = state.labels.spacing
    what = f"{'grow' if d > 0 else 'shrink'} {lt.name(state, value)} by {abs(d):g} mm"
    return lt.apply(state, lambda ids, _: margin_op(ids, c, d, spacing=spacing,
                                                    overwrite=o.overwrite), what)


class MarginEffect(lt.LabelToolEffect):
    """Margin: Grow / Shrink buttons for the Edit tab's object."""

    tool = Tool.MARGIN
    label = "Margin"
    section = "margin"

    def draw_options(self, ui, imgui, st: ViewerState, ed: EditorState) -> None:
        o = lt.options(st, self.tool, MarginOptions)
        imgui.set_next_item_width(120)
        changed, mm = imgui.input_float("margin (mm)", o.mm, 0.5, 2.0, "%.1f")
        ui._rect(imgui, "edit:margin_mm")
        if changed:
            popup.report(st, set_margin, mm=mm)
        imgui.same_line()
        changed, v = imgui.checkbox("over other objects##margin", o.overwrite)
        ui._rect(imgui, "edit:margin_overwrite")
        if changed:
            popup.report(st, set_margin, overwrite=v)
        has = st.labels is not None and ed.value in st.object_values()
        imgui.begin_disabled(not has or previewing(st))
        if imgui.button("Grow##margin"):
            popup.report(st, grow_margin, ed.value, o.mm)
        ui._rect(imgui, "edit:margin_grow")
        imgui.same_line()
        if imgui.button("Shrink##margin"):
            popup.report(st, grow_margin, ed.value, -o.mm)
        ui._rect(imgui, "edit:margin_shrink")
        imgui.end_disabled()
        self.draw_job(ui, imgui, st)
