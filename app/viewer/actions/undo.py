"""Undo and redo of the state's history: LUT edits, label replacements, the Segment editor's region
edits. (A section of the panel's actions: :mod:`tagcast.viewer.actions`.)"""

from __future__ import annotations

from tagcast.model.state import Edit, ViewerState
from tagcast.viewer.actions.lut import apply_entries
from tagcast.viewer.actions.scene import set_seed_layer
from tagcast.viewer.editor.state import choose_listed_object
from tagcast.viewer.editor.tools import restore


def undo(state: ViewerState) -> bool:
    """Undo the last table edit or label replacement; False when there is nothing to undo."""
    return _step(state, "undo")


def redo(state: ViewerState) -> bool:
    """Redo the last undone step; False when there is nothing to redo."""
    return _step(state, "redo")


def _step(state: ViewerState, verb: str) -> bool:
    """Move one edit from the undo stack to the redo stack (or back) and apply that side."""
    h = state.history
    source, target = (h.undo_stack, h.redo_stack) if verb == "undo" else (h.redo_stack, h.undo_stack)
    if not source:
        return False
    edit = source.pop()
    _restore(state, edit, edit.before if verb == "undo" else edit.after)
    if state.editor is not None:
        # the Edit tab's menus name an object the labels hold: an undone New object (or
        # first Grow) left them empty while other objects remained
        choose_listed_object(state)
    target.append(edit)
    h.seal()
    state.status = f"{verb}: {edit.description}"
    return True


def _restore(state: ViewerState, edit: Edit, side) -> None:
    if edit.kind == "lut":
        apply_entries(state, side)
    elif edit.kind == "region":
        restore(state, side)  # a Segment-editor edit: only its box changes
    else:
        labels, lut, *seeds = side     # the seed layer too when the replacement changed it
        old_revision = state.lut.revision
        state.labels = labels
        state.lut = lut.copy()
        # a restored LUT must look "changed" to the uploader, whatever revision it was saved with
        state.lut.revision = max(state.lut.revision, old_revision) + 1
        state.selection &= set(state.object_values())
        state.labels_changed(None)
        if seeds:
            set_seed_layer(state, seeds[0])
