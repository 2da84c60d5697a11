"""The Margin effect: grow or shrink the chosen object by a distance in mm (a Euclidean distance
transform on the voxel grid, so anisotropic voxels grow by the same mm in every direction);
growing takes background only, unless "over other objects" is ticked.  One undo step."""

from __future__ import annotations

from dataclasses import dataclass

from tagcast.errors import TagcastError
from tagcast.model.state import ViewerState
from tagcast.segmentation.editing import margin as margin_op
from tagcast.viewer.editor import label_tools as lt
from tagcast.viewer import disabled
from tagcast.viewer.editor import rows
from tagcast.viewer.editor.state import EditorState, Tool, checked_mm


@dataclass
class MarginOptions:
    mm: float = 3.0
    overwrite: bool = False


def set_margin(state: ViewerState, *, mm=None, overwrite=None) -> None:
    """The margin in mm (> 0; Grow adds it, Shrink takes it away) and whether growing may take
    other objects' voxels."""
    o = lt.options(state, Tool.MARGIN, MarginOptions)
    if mm is not None:
        o.mm = checked_mm(mm, "margin")
    if overwrite is not None:
        o.overwrite = bool(overwrite)


def grow_margin(state: ViewerState, value, mm: float | None = None):
    """Grow object ``value`` by ``mm`` (default the set margin; negative shrinks): one undo step."""
    o = lt.options(state, Tool.MARGIN, MarginOptions)
    d = o.mm if mm is None else float(mm)
    c = lt.object_id(state, value)
    spacing = state.labels.spacing
    what = f"{'grow' if d > 0 else 'shrink'} {lt.name(state, value)} by {abs(d):g} mm"
    short = under_a_voxel(state, d)
    if short:
        raise TagcastError(f"{what}: {short}")
    return lt.apply(state, lambda ids, _: margin_op(ids, c, d, spacing=spacing,
                                                    overwrite=o.overwrite), what)


def under_a_voxel(state: ViewerState, mm: float) -> str | None:
    """Why a margin of ``mm`` would change no voxel here (under one voxel), or None."""
    if state.labels is None:
        return None
    finest = min(float(s) for s in state.labels.spacing)
    if abs(mm) + 1e-6 < finest:   # no voxel centre lies that close: it would change nothing
        return (f"{abs(mm):g} mm is under one voxel here ({finest:g} mm), so no voxel would "
                f"change; use {finest:g} mm or more")
    return None


class MarginEffect(lt.LabelToolEffect):
    """Margin: Grow / Shrink buttons for the Edit tab's object."""

    tool = Tool.MARGIN
    label = "Margin"
    section = "margin"

    def draw_options(self, ui, imgui, st: ViewerState, ed: EditorState) -> None:
        o = lt.options(st, self.tool, MarginOptions)
        rows.millimetres(ui, imgui, st, "margin (mm)", o.mm, "edit:margin_mm", set_margin, "mm")
        imgui.same_line()
        rows.switch(ui, imgui, st, "over other objects##margin", o.overwrite,
                    "edit:margin_overwrite", set_margin, "overwrite")
        why = disabled.first(under_a_voxel(st, o.mm), disabled.object_missing(st, ed))
        rows.apply_button(ui, imgui, st, "Grow##margin", "edit:margin_grow", why, grow_margin,
                          ed.value, o.mm, line=False)
        imgui.same_line()
        rows.apply_button(ui, imgui, st, "Shrink##margin", "edit:margin_shrink", why,
                          grow_margin, ed.value, -o.mm)
        self.draw_job(ui, imgui, st)
