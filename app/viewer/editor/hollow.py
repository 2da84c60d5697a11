"""The Hollow effect: the chosen object becomes a shell of a given thickness (mm) inside its
surface; the inside becomes background.  One undo step."""

from __future__ import annotations

from dataclasses import dataclass

from tagcast.model.state import ViewerState
from tagcast.segmentation.editing import hollow as hollow_op
from tagcast.viewer.editor import label_tools as lt
from tagcast.viewer import disabled
from tagcast.viewer.editor import rows
from tagcast.viewer.editor.state import EditorState, Tool, checked_mm


@dataclass
class HollowOptions:
    mm: float = 2.0


def set_shell(state: ViewerState, mm) -> None:
    """The shell thickness in mm (> 0)."""
    lt.options(state, Tool.HOLLOW, HollowOptions).mm = checked_mm(mm, "shell thickness")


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
        rows.millimetres(ui, imgui, st, "shell (mm)", o.mm, "edit:hollow_mm", set_shell, "mm")
        imgui.same_line()
        # "Hollow" alone is the tool radio's ID
        rows.apply_button(ui, imgui, st, "Hollow##apply", "edit:hollow",
                          disabled.object_missing(st, ed), hollow_object, ed.value)
        self.draw_job(ui, imgui, st)
