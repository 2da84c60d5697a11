"""The base of the Segment editor's effects: one module per effect, one :class:`Effect` each.

As in 3D Slicer's Segment Editor, an effect owns its options panel (:meth:`Effect.draw_options`),
its mouse handling (:meth:`Effect.press` / :meth:`Effect.move` / :meth:`Effect.release`) and its
apply step, which ends in **one undoable edit**: the effect collects its changes in a
:class:`~tagcast.viewer.editor.history.PendingEdit` and commits it once (a whole drag, one
click, one button) — the host (:mod:`tagcast.viewer.editor.history`, ``actions.undo``) owns
undo and redo.  The effects are listed in :data:`tagcast.viewer.editor.tools.EFFECTS`, keyed by
:class:`~tagcast.viewer.editor.state.Tool`.
"""

from __future__ import annotations

from typing import ClassVar

from tagcast.model.state import Edit, ViewerState
from tagcast.viewer.editor.state import EditorState, Tool


class Effect:
    """One tool of the Edit tab.  Subclasses set the class attributes and override what they do.

    ``section`` is the title of the options panel's collapsing header (effects that share one —
    paint and erase — draw it once, from the first of them in the table).  ``brush``: the views
    draw the brush footprint and a drag is a stroke; ``redraws_3d``: a drag changes the 3D
    picture, so the 3D view renders at drag quality until the button is let go."""

    tool: ClassVar[Tool]
    label: ClassVar[str] = ""          # the tool's radio button
    key: ClassVar[str | None] = None   # its keyboard shortcut
    section: ClassVar[str | None] = None
    takes_mouse: ClassVar[bool] = True
    brush: ClassVar[bool] = False
    redraws_3d: ClassVar[bool] = False

    # ---- the options panel ---------------------------------------------------------------------
    def draw_options(self, ui, imgui, st: ViewerState, ed: EditorState) -> None:
        """Draw this effect's options under its ``section`` header.  ``ui`` is the Edit tab
        (``ui._rect(imgui, name)`` records a widget for the headless tests, ``ui.grower_factory``)."""

    def chosen(self, state: ViewerState, ed: EditorState) -> None:
        """The tool was just chosen (nothing by default)."""

    # ---- the mouse -----------------------------------------------------------------------------
    def press(self, state: ViewerState, ijk, *, plane_axis: int | None) -> None:
        """Left press at voxel ``ijk`` (``plane_axis``: the slice view's fixed axis, None in 3D)."""

    def move(self, state: ViewerState, ijk, *, plane_axis: int | None) -> None:
        """The mouse moved with the button held (``ijk`` None: off the volume)."""

    def release(self, state: ViewerState) -> Edit | None:
        """The button was let go: the apply step of a drag; returns the one edit it pushed."""
        return None

    # ---- what the views show -------------------------------------------------------------------
    def brush_value(self, ed: EditorState) -> int | None:
        """The label value whose colour the brush footprint takes (None: white)."""
        return None

    def poll(self, state: ViewerState, *, grower_factory=None) -> None:
        """Every frame: apply work that finished in the background (nothing by default)."""
