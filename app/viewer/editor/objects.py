"""Objects in the Segment editor: create, delete and merge — each one undo step.

Deleting or merging keeps the gone values as unused slots of the value table
(:func:`tagcast.model.labels.unused`), so no other compact ID moves and only the object's box
is uploaded.
"""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np

from tagcast.errors import TagcastError
from tagcast.model import label_edits as le
from tagcast.model.labels import has_object, set_unused, unused
from tagcast.model.state import ViewerState, label_value
from tagcast.viewer.editor import seed_follow
from tagcast.viewer.editor.history import PendingEdit
from tagcast.viewer.editor.state import (
    add_value,
    editor,
    ensure_labels,
    lut_row,
    no_preview,
    set_value,
)
from tagcast.wording import count


def create_object(state: ViewerState, name: str | None = None, value=None) -> int:
    """A new, empty object, chosen as the brush's and the seeds' object.  Its value is
    ``value`` when given (a free label value: not another object's), else
    :func:`new_object_value`'s (a colour table's next free class — ``name`` given: the free
    class of that name, e.g. TotalSegmentator's 5 for "liver" — else the next value above the
    largest).  A ``name`` another object already has is kept (objects are told apart by their
    values, as in Slicer) and the status says so.  One undo step.
    Not during a grow preview: a Discard would drop it from the preview's labels."""
    no_preview(state)
    ensure_labels(state)
    value = new_object_value(state, name) if value is None else free_value(state, value)
    row = _table_rows(state).get(value)      # a colour table's free row keeps its colour
    if row is None:
        row = lut_row(state, value, name or f"object {value}")
    elif name and _key(name) != _key(row.name):
        row = replace(row, name=name)     # (a class's name as typed keeps the table's spelling)
    pending = PendingEdit(state)
    add_value(state, value)
    pending.lut(value, row)
    pending.commit(f"create object {value}")
    set_value(state, value)
    editor(state).seed_value = value      # the new object is what the seeds are for, too
    made = lut_row(state, value).name
    clash = name_clash(state, value, made)
    state.status = f"created object {value}: {made}" + (f" — {clash}" if clash else "")
    return value


def create_object_from_text(state: ViewerState, text: str) -> int:
    """New object as the Edit tab's field asks: empty — the next free class; "5" — value 5
    (its colour-table name, e.g. TotalSegmentator's liver); "liver" — the free class of that
    name (any case; "kidney left" finds kidney_left); "5 liver" or "5: liver" — both."""
    value, name = parse_choice(text)
    return create_object(state, name, value)


def parse_choice(text: str) -> tuple[int | None, str | None]:
    """``(value, name)`` of the new-object field's text (None for what it leaves out)."""
    text = " ".join(str(text or "").split())
    m = re.fullmatch(r"(-?\d+)(?:(?:\s*:\s*|\s+)(.*))?", text)   # a number, then ":" or a space
    if m:
        return int(m.group(1)), (m.group(2) or None)
    return None, (text or None)


def free_value(state: ViewerState, value) -> int:
    """``value`` checked as a new object's label value: an integer, not 0, no object yet."""
    if isinstance(value, (int, np.integer)) and value <= 0:   # typed in the field: said plainly
        raise TagcastError(f"value {int(value)}: an object's value is a whole number of 1 or more "
                           "(0 is the background)")
    value = label_value(value)
    lab = state.labels
    if lab is not None and has_object(lab, value) and value not in unused(lab):
        raise TagcastError(f"value {value} is already object {value} '{lut_row(state, value).name}'; "
                           "give a free value, or leave the field empty for the next free class")
    return value


def _key(name) -> str:
    """A name as compared: case, runs of spaces and underscores do not count ("Kidney left"
    is TotalSegmentator's kidney_left)."""
    return " ".join(str(name or "").replace("_", " ").split()).casefold()


def new_object_value(state: ViewerState, name: str | None = None) -> int:
    """The value New object takes.

    The colour table's rows that are no object yet (a preset such as ``--lut totalseg`` names
    117 classes; the labels hold a few) are offered first, so that a new object is never a
    second "liver": the smallest free row whose name no object carries (``name`` given: only
    the free row of that name).  Without such a row, the next value above every value and row.
    Deleted objects' values (unused slots, which Ctrl+Z of the delete takes back) are skipped,
    unless ``name`` asks for that class again."""
    lab = state.labels
    present = {int(v) for v in lab.values} if lab is not None else {0}
    slots = set(unused(lab))
    taken = {_key(state.lut.entries[v].name) for v in present - slots - {0}
             if v in state.lut.entries}
    rows = _table_rows(state)
    free = [(v, e) for v, e in sorted(rows.items()) if v > 0 and v not in present and e.name]
    if name:                 # a named object takes its own row, never another class's —
        # a deleted object's class too: a new "liver" after deleting the liver is 5 again
        free = [(v, e) for v, e in sorted(rows.items()) if v > 0 and e.name
                and (v not in present or v in slots) and _key(e.name) == _key(name)]
    for v, e in free:
        if _key(e.name) not in taken:
            return v
    return max(list(present) + list(rows) + [0]) + 1


def _table_rows(state: ViewerState) -> dict:
    """The colour table's rows by value: the LUT's own and, for a TotalSegmentator preset that
    was limited to a label file's values (``--lut totalseg`` with ``--labels``), every class of
    its task too — so New object still offers the classes the file lacks."""
    from tagcast.model import lut_presets

    rows = dict(state.lut.entries)
    task = lut_presets.totalseg_task_of(state.lut)
    if task is not None:
        for v, e in lut_presets.totalseg_lut(task=task).entries.items():
            rows.setdefault(v, e)
    return rows


def name_clash(state: ViewerState, value: int, name: str) -> str | None:
    """What else carries ``name`` (another object, or a colour-table row of a value that is no
    object), said so that two objects never share a name silently; None when nothing does."""
    key = _key(name)
    if not key:
        return None
    objects = set(state.object_values())
    others = [v for v, e in sorted(state.lut.entries.items())
              if v != int(value) and _key(e.name) == key]
    if not others:
        return None
    shown = [v for v in others if v in objects]
    if shown:
        return (f"object {shown[0]} is also named '{state.lut.entries[shown[0]].name}': two "
                "objects share the name, "
                "told apart by their values; rename one to keep them distinct")
    return (f"'{name}' is value {others[0]}'s name in the colour table, and this object keeps "
            f"value {int(value)}: two values now carry the name (rename one to keep them "
            f"distinct; for an object of value {others[0]}, type '{name}' beside New object)")


def delete_object(state: ViewerState, value: int) -> None:
    """Delete an object: its voxels become 0, its row and its grow seeds go — one undo step
    (Ctrl+Z brings back all three)."""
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
    # its seeds go with it, in the same undo step: left in the layer they were saved with the
    # labels, and grew the next object given this value (a new "liver" after deleting the liver)
    seeds = seed_follow.retarget(state, {value: 0})
    gone, _ = seed_follow.removed_and_moved(seeds)
    seed_follow.commit(state, [pending, seeds], f"delete object {value}")
    state.status = (f"deleted {value}: {name}" + (f" and its {count(gone, 'seed voxel')}" if gone
                                                   else "") + " (Ctrl+Z undoes)")
    ed = editor(state)
    if ed.value == value:
        ed.value = None
    if ed.seed_value == value:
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
    # their seeds grow the kept object now (they were left with the gone values, which the next
    # Grow ignores), in the same undo step as the voxels
    seeds = seed_follow.retarget(state, {v: into for v in vals if v != into})
    seed_follow.commit(state, [pending, seeds], f"merge {', '.join(map(str, vals))} into {into}")
    state.status = f"merged {', '.join(map(str, vals))} into {into}: {lut_row(state, into).name}"
    state.selection = {into}
    ed = editor(state)
    if ed.seed_value in vals:
        ed.seed_value = into
    return into
