"""What the Segment Editor's label tools (threshold, scissors, fill between slices, smoothing,
margin, hollow, logical operators) share: each runs one pure operation of
:mod:`tagcast.segmentation.editing` on the labels' compact IDs (a label map like any other, so
no copy in file values is made) and commits the voxels that changed as **one undo step**.

The operations speak label values; here the object's compact ID stands in for its value, and a
new object gets its value added to the table (and a LUT row) inside the same step.
"""

from __future__ import annotations

import numpy as np
from tagcast.errors import TagcastError
from tagcast.model import label_edits as le
from tagcast.model.labels import has_object
from tagcast.model.state import Edit, ViewerState, label_value
from tagcast.segmentation.errors import SegmentationError
from tagcast.viewer.editor.history import PendingEdit
from tagcast.viewer.editor.state import add_value, editor, ensure_labels, lut_row, no_preview


def options(state: ViewerState, tool, factory):
    """The per-viewer settings of one effect (made by ``factory`` on first use)."""
    store = editor(state).options
    if tool not in store:
        store[tool] = factory()
    return store[tool]


def object_id(state: ViewerState, value, what: str = "object") -> int:
    """The compact ID of an existing object ``value`` (a one-line error when there is none)."""
    if value is None:
        raise TagcastError(f"choose the {what} first (the Edit tab's object menu)")
    value = label_value(value)
    if not has_object(state.labels, value):
        raise TagcastError(f"no object with label {value}")
    c = state.labels.compact_of(value)
    if not (state.labels.ids == c).any():   # in the table, but every voxel was taken or erased
        raise TagcastError(f"{what} {value} '{name(state, value)}' has no voxels")
    return c


def _changed_box(before: np.ndarray, after: np.ndarray):
    changed = before != after
    if not changed.any():
        return None
    return le.bbox(changed)


def apply(state: ViewerState, operation, description: str, *, new_value: int | None = None,
          status: str | None = None) -> Edit | None:
    """Run ``operation(ids, new_id)`` → new IDs (``new_id``: the compact ID of ``new_value``,
    added to the table first when it is new, or None) and commit what changed as one step.

    Returns the Edit, or None (and says so in the status line) when nothing changed."""
    no_preview(state)
    lab = ensure_labels(state)
    pending = PendingEdit(state)          # before a new value changes the table
    new_id = None
    if new_value is not None:
        new_value = label_value(new_value)
        if new_value == 0:
            raise TagcastError("0 is the background; choose an object")
        if new_value not in state.lut.entries:
            pending.lut(new_value, lut_row(state, new_value))
        new_id = add_value(state, new_value)
        lab = state.labels
    try:
        out = operation(lab.ids, new_id)
    except SegmentationError as err:      # the backend's one-line EditingError
        pending.commit(description)       # a new empty object stays undoable
        raise TagcastError(str(err)) from None
    box = _changed_box(lab.ids, out)
    if box is not None:
        before = lab.ids[box].copy()
        lab.ids[box] = out[box]
        pending.add(le.LabelChange(box, before, lab.ids[box].copy()))
    edit = pending.commit(description)
    if box is None:
        state.status = f"{description}: nothing changed"
    else:
        n = int((before != lab.ids[box]).sum())
        state.status = status or f"{description}: {n} voxels changed"
    return edit


def name(state: ViewerState, value) -> str:
    return lut_row(state, int(value)).name if value is not None else ""
