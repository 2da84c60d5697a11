"""Objects in the Segment editor: create, delete and merge — each one undo step.

Deleting or merging keeps the gone values as unused slots of the value table
(:func:`tagcast.model.labels.unused`), so no other compact ID moves and only the object's box
is uploaded.
"""

from __future__ import annotations

from tagcast.errors import TagcastError
from tagcast.model import label_edits as le
from tagcast.model.labels import has_object, set_unused, unused
from tagcast.model.state import ViewerState, label_value
from tagcast.viewer.editor.history import PendingEdit
from tagcast.viewer.editor.state import (
    add_value,
    editor,
    ensure_labels,
    lut_row,
    no_preview,
    set_value,
)


def create_object(state: ViewerState, name: str | None = None) -> int:
    """A new, empty object (the next value above the largest), chosen as the brush's object.
    Not during a grow preview: a Discard would drop it from the preview's labels."""
    no_preview(state)
    lab = ensure_labels(state)
    known = [int(v) for v in lab.values] + list(state.lut.entries)
    value = max(known + [0]) + 1
    pending = PendingEdit(state)
    add_value(state, value)
    pending.lut(value, lut_row(state, value, name or f"object {value}"))
    pending.commit(f"create object {value}")
    set_value(state, value)
    editor(state).seed_value = value      # the new object is what the seeds are for, too
    state.status = f"created object {value}"
    return value


def delete_object(state: ViewerState, value: int) -> None:
    """Delete an object: its voxels become 0 and its row goes."""
    value = label_value(value)
    no_preview(state)
    lab = state.labels
    if not has_object(lab, value):
        raise TagcastError(f"no object with label {value} to delete")
    pending = PendingEdit(state)
    # its voxels become 0; its compact ID stays as an unused slot, so no other ID moves and
    # only the object's box is uploaded
    pending.add(le.relabel(lab.ids, {lab.compact_of(value): 0}))
    set_unused(lab, unused(lab) | {value})
    name = lut_row(state, value).name
    pending.lut(value, None)
    pending.commit(f"delete object {value}")
    state.status = f"deleted {value}: {name} (Ctrl+Z undoes)"
    ed = editor(state)
    if ed.value == value:
        ed.value = None
    if ed.seed_value == value:    # its seeds stay in the layer but no longer grow (grow_inputs)
        ed.seed_value = None


def merge_objects(state: ViewerState, values, into: int | None = None) -> int:
    """Merge objects: every voxel of ``values`` becomes ``into`` (default: the smallest value);
    the merged rows go.  Returns the value kept."""
    vals = sorted({label_value(v) for v in values})
    no_preview(state)
    lab = state.labels
    if lab is None or len(vals) < 2:
        raise TagcastError("select two or more objects to merge")
    missing = [v for v in vals if not has_object(lab, v)]
    if missing:
        raise TagcastError(f"cannot merge: no object with label {missing[0]}")
    into = vals[0] if into is None else label_value(into)
    pending = PendingEdit(state)
    target = add_value(state, into)
    # the merged objects' voxels take the kept ID; their IDs stay as unused slots (see delete)
    pending.add(le.relabel(lab.ids, {lab.compact_of(v): target for v in vals if v != into}))
    set_unused(lab, unused(lab) | {v for v in vals if v != into})
    for v in vals:
        if v != into:
            pending.lut(v, None)
    pending.commit(f"merge {', '.join(map(str, vals))} into {into}")
    state.status = f"merged {', '.join(map(str, vals))} into {into}: {lut_row(state, into).name}"
    state.selection = {into}
    ed = editor(state)
    if ed.seed_value in vals:
        ed.seed_value = into
    return into
