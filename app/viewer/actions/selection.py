"""The selection of rows (objects) in the table. (A section of the panel's actions:
:mod:`tagcast.viewer.actions`.)"""

from __future__ import annotations

from tagcast.errors import TagcastError
from tagcast.model.state import ViewerState, label_value
from tagcast.viewer.actions.lut import filtered_values


def select(state: ViewerState, value: int | None, *, add: bool = False) -> None:
    """Select an object's row (``add`` keeps the others, toggling this one); None clears."""
    if value is None:
        if not add:
            state.selection = set()
        return
    value = label_value(value)
    if value not in state.object_values():
        raise TagcastError(f"no object with label {value} to select")
    if add:
        state.selection ^= {value}
    else:
        state.selection = {value}


def select_all(state: ViewerState) -> None:
    state.selection = set(filtered_values(state))


def select_none(state: ViewerState) -> None:
    state.selection = set()


def select_invert(state: ViewerState) -> None:
    state.selection = set(filtered_values(state)) - state.selection
