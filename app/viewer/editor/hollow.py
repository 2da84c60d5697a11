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
    mm: float | None = None          # None: the grid's default (default_shell_mm)


DEFAULT_MM = 2.0


def default_shell_mm(state: ViewerState) -> float:
    """The shell a user gets before typing one: 2 mm, or one voxel where the voxels are coarser
    (3 mm on 3 mm voxels: a 2 mm shell holds no voxel there)."""
    spacing = state.labels.spacing if state.labels is not None else (
        state.volume.spacing if state.volume is not None else None)
    return DEFAULT_MM if spacing is None else max(DEFAULT_MM, min(float(s) for s in spacing))


def shell_mm(state: ViewerState) -> float:
    """The shell thickness Hollow uses: the one set, else the grid's default."""
    o = lt.options(state, Tool.HOLLOW, HollowOptions)
    return o.mm if o.mm is not None else default_shell_mm(state)


def too_thin(state: ViewerState) -> str | None:
    """Why the set shell cannot be made here (thinner than the voxels), or None."""
    if state.labels is None:
        return None
    finest = min(float(s) for s in state.labels.spacing)
    d = shell_mm(state)
    if d + 1e-6 < finest:
        return (f"a {d:g} mm shell is thinner than the voxels ({finest:g} mm): "
                f"use {finest:g} mm or more")
    return None


def set_shell(state: ViewerState, mm) -> None:
    """The shell thickness in mm (> 0)."""
    lt.options(state, Tool.HOLLOW, HollowOptions).mm = checked_mm(mm, "shell thickness")


def hollow_object(state: ViewerState, value, mm: float | None = None):
    """Hollow object ``value`` to a shell ``mm`` thick (default the set thickness)."""
    d = shell_mm(state) if mm is None else float(mm)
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
        rows.millimetres(ui, imgui, st, "shell (mm)", shell_mm(st), "edit:hollow_mm", set_shell,
                         "mm")
        imgui.same_line()
        # "Hollow" alone is the tool radio's ID
        rows.apply_button(ui, imgui, st, "Hollow##apply", "edit:hollow",
                          disabled.first(too_thin(st), disabled.object_missing(st, ed)),
                          hollow_object, ed.value)
        self.draw_job(ui, imgui, st)
