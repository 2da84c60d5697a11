"""The Hollow effect: the chosen object becomes a shell of a given thickness (mm) inside its
surface; the inside becomes background.  One undo step."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tagcast.errors import TagcastError
from tagcast.model.state import ViewerState
from tagcast.segmentation.editing import hollow as hollow_op
from tagcast.viewer.actions import popup
from tagcast.viewer.editor import label_tools as lt
from tagcast.viewer.editor.state import EditorState, Tool, previewing


@dataclass
class HollowOptions:
    mm: float = 2.0


def set_shell(state: ViewerState, mm) -> None:
    """The shell thickness in mm (> 0)."""
    d = float(mm)
    if not np.isfinite(d) or d <= 0 or d > 1000:
        raise TagcastError(f"shell thickness {mm!r} mm: expected a number above 0 and up to 1000")
    lt.options(state, Tool.HOLLOW, HollowOptions).mm = d


def hollow_object(state: ViewerState, value, mm: float | None = None):
    """Hollow object ``value`` to a shell ``mm`` thick (default the set thickness)."""
    d = lt.options(state, Tool.HOLLOW, HollowOptions).mm if mm is None else float(mm)
    c = lt.object_id(state, value)
    spacing = state.labels.spacing
    return lt.apply(state, lambda ids, _: hollow_op(ids, c, d, spacing=spacing),
                    f"hollow {lt.name(state, value)} to a {d:g} mm shell")


class HollowEffect(lt.LabelToolEffect):
    """Hollow: shell thickness and a button for the Edit tab's object."""

    tool = Tool.HOLLOW
    label = "Hollow"
    section = "hollow"

    def draw_options(self, ui, imgui, st: ViewerState, ed: EditorState) -> None:
        o = lt.options(st, self.tool, HollowOptions)
        imgui.set_next_item_width(120)
        changed, mm = imgui.input_float("shell (mm)", o.mm, 0.5, 2.0, "%.1f")
        ui._rect(imgui, "edit:hollow_mm")
        if changed:
            popup.report(st, set_shell, mm)
        imgui.same_line()
        has = st.labels is not None and ed.value in st.object_values()
        imgui.begin_disabled(not has or previewing(st))
        if imgui.button("Hollow##apply"):  # "Hollow" alone is the tool radio's ID
            popup.report(st, hollow_object, ed.value)
        ui._rect(imgui, "edit:hollow")
        imgui.end_disabled()
        self.draw_job(ui, imgui, st)
