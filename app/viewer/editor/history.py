"""Undo steps and region uploads of the Segment editor's edits.

An edit changes the labels (compact IDs, in place) or the seed layer inside a box.  A
:class:`PendingEdit` collects what one step changed — each :class:`~tagcast.model.label_edits.
LabelChange` with the value table it was made under, the LUT rows it set — and
:meth:`PendingEdit.commit` pushes ``Edit("region", …)`` with a :class:`RegionSide` before and
after: the box's content in the value table of that side, the value table, the LUT rows.
:func:`restore_region` is what undo/redo call (from :mod:`tagcast.viewer.actions`).

Every change is announced with :meth:`ViewerState.labels_changed` (its box, logged in
``state.label_regions``); the frame asks :func:`regions_since` which boxes to upload, or whether
the whole ID texture must go (a step that moved compact IDs logs no box).

Deleted and merged objects stay in the value table as unused slots (see
:func:`tagcast.model.labels.unused`), so no other compact ID moves.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from tagcast.model import label_edits as le
from tagcast.model.labels import recompact, set_unused, set_values, unused
from tagcast.model.lut import LutEntry
from tagcast.model.state import Edit, ViewerState
from tagcast.viewer.editor.state import editor, ensure_labels, seed_layer, seeds_touched
from tagcast.viewer.fine_levels import check_editable


@dataclass
class RegionSide:
    """One side (before or after) of a region edit."""

    layer: str                         # "labels" or "seeds"
    box: tuple
    block: np.ndarray
    values: np.ndarray | None = None   # labels.values on this side (labels layer)
    lut: dict = field(default_factory=dict)   # value -> LutEntry or None (absent)
    unused: frozenset = frozenset()    # the unused slots of ``values`` on this side

    @property
    def nbytes(self) -> int:
        return int(self.block.nbytes)


@dataclass
class LayerSides:
    """One side of a step that changed both layers (a merge moves the merged objects' seeds
    too): its :class:`RegionSide` per layer, restored together, so one undo puts back both."""

    sides: tuple

    @property
    def layer(self) -> str:
        return "+".join(s.layer for s in self.sides)

    @property
    def nbytes(self) -> int:
        return sum(s.nbytes for s in self.sides)


# ---- the region log (for the uploader) ----------------------------------------------------------
def regions_since(state: ViewerState, revision) -> list | None:
    """The boxes changed after labels ``revision``, or None when a full upload is needed (a step
    without a box: a label replacement, new compact IDs, or a log that no longer reaches back)."""
    if revision is None or revision > state.labels_revision:
        return None
    by_rev = dict(state.label_regions)
    out = []
    for rev in range(int(revision) + 1, state.labels_revision + 1):
        box = by_rev.get(rev)
        if box is None:
            return None
        out.append(box)
    return _merge_boxes(out)


def _merge_boxes(boxes: list) -> list:
    """One union box when it is not much bigger than the boxes themselves (each region upload
    also refreshes the brick occupancy around it: measured ~30 ms per call at 256³, whatever
    the box size — so a frame's 20 dabs are better sent as one box)."""
    def size(b):
        return int(np.prod([max(s.stop - s.start, 0) for s in b]))

    boxes = [b for b in boxes if size(b) > 0]     # a table-only step (an empty object) logs ()
    if len(boxes) < 2:
        return boxes
    union = None
    for b in boxes:
        union = le.union_box(union, b)
    total = sum(size(b) for b in boxes)
    return [union] if size(union) <= max(8 * total, 64 ** 3) else boxes


def apply_lut(state: ViewerState, entries: dict) -> None:
    state.lut.apply_entries(entries)


# ---- committing and restoring a region edit ---------------------------------------------------
class PendingEdit:
    """Collects one undo step: the values/LUT before, the boxes changed, then :meth:`commit`.

    ``layer`` is ``"labels"`` (``state.labels.ids``) or ``"seeds"`` (the editor's seed layer).
    Every edit starts here, so a brick-cache scene refuses them all here (its labels are a
    coarse level of finer data: :func:`~tagcast.viewer.fine_levels.edit_refusal`)."""

    def __init__(self, state: ViewerState, layer: str = "labels"):
        check_editable(state)
        self.state = state
        self.layer = layer
        lab = state.labels
        self.values = None if lab is None else lab.values.copy()
        self.unused = unused(lab)
        self.changes: list[le.LabelChange] = []
        self.lut_before: dict = {}

    def lut(self, value: int, entry: LutEntry | None) -> None:
        """Set (or with None remove) a LUT row as part of this step."""
        value = int(value)
        self.lut_before.setdefault(value, (replace(self.state.lut.entries[value])
                                           if value in self.state.lut.entries else None))
        apply_lut(self.state, {value: entry})

    def add(self, change: le.LabelChange | None, *, upload: bool = True) -> None:
        """Record a change made to the layer (its blocks are in the value table of *now*)."""
        if change is None:
            return
        lab = self.state.labels
        self.changes.append((change, None if self.layer != "labels" else lab.values))
        if upload:
            self.state.labels_changed(change.box)

    def commit(self, description: str) -> Edit | None:
        """Push the step (None when nothing changed).  The before block is rebuilt from the
        current content with each change's old content laid back, newest first, every block
        translated into the value table at the start of the step."""
        edit = self.edit(description)
        if edit is not None:
            self.state.history.push(edit)
            self.pushed(edit)
        return edit

    def edit(self, description: str) -> Edit | None:
        """The step as an :class:`Edit`, not pushed (None when nothing changed); after pushing
        it, call :meth:`pushed`.  :func:`commit_together` pushes several as one step."""
        st = self.state
        array = self._array()
        labels_layer = self.layer == "labels"
        values_after = st.labels.values if labels_layer else None
        unused_after = unused(st.labels) if labels_layer else frozenset()
        values_changed = labels_layer and not np.array_equal(self.values, values_after)
        slots_changed = labels_layer and unused_after != self.unused
        if not self.changes and not values_changed and not slots_changed and not self.lut_before:
            return None
        box = None
        for ch, _ in self.changes:
            box = le.union_box(box, ch.box)
        if box is None:
            box = tuple(slice(0, 0) for _ in array.shape)
        after = array[box].copy()
        before = recompact(after, values_after, self.values) if values_changed else after.copy()
        for ch, values_at in reversed(self.changes):
            local = tuple(slice(c.start - b.start, c.stop - b.start) for c, b in zip(ch.box, box))
            old = ch.before
            if labels_layer and not np.array_equal(values_at, self.values):
                old = recompact(old, values_at, self.values)
            before[local] = old
        lut_after = {v: (replace(st.lut.entries[v]) if v in st.lut.entries else None)
                     for v in self.lut_before}
        return Edit("region", description,
                    RegionSide(self.layer, box, before, self.values, dict(self.lut_before),
                               self.unused),
                    RegionSide(self.layer, box, after, values_after, lut_after, unused_after))

    def pushed(self, edit: Edit) -> None:
        """What follows the push of this step's :meth:`edit`."""
        st = self.state
        if self.layer != "labels":
            return
        table_changed = (not np.array_equal(edit.before.values, edit.after.values)
                         or edit.before.unused != edit.after.unused)
        if table_changed and not self.changes:
            st.labels_changed(edit.after.box)   # a new or deleted empty object: nothing to upload
        st.selection &= set(st.object_values())

    def _array(self) -> np.ndarray:
        st = self.state
        return st.labels.ids if self.layer == "labels" else st.editor.seeds


def commit_together(pendings, description: str) -> Edit | None:
    """Push the steps of ``pendings`` (one per layer) as ONE undo step; None when none changed
    anything.  A single changed layer is pushed as its own plain step."""
    made = [(p, p.edit(description)) for p in pendings]
    made = [(p, e) for p, e in made if e is not None]
    if not made:
        return None
    if len(made) == 1:
        edit = made[0][1]
    else:
        edit = Edit("region", description, LayerSides(tuple(e.before for _, e in made)),
                    LayerSides(tuple(e.after for _, e in made)))
    made[0][0].state.history.push(edit)
    for p, e in made:
        p.pushed(e)
    return edit


def restore_region(state: ViewerState, side: RegionSide) -> None:
    """Undo/redo of a region edit: put ``side`` back (block, value table, LUT rows).  A grow
    preview on show is the caller's to end first (:func:`tagcast.viewer.editor.tools.restore`)."""
    if side.layer == "seeds":
        ed = editor(state)
        seed_layer(state, int(side.block.max(initial=0)))
        seed_layer(state, int(side.block.min(initial=0)))    # a cut marker is below 0
        ed.seeds[side.box] = side.block
        seeds_touched(ed, side.box)
        ed.seeds_wiped += 1
        return
    lab = ensure_labels(state)
    full = set_values(lab, side.values)
    if side.block.dtype != lab.ids.dtype:
        full = True
    lab.ids[side.box] = side.block
    set_unused(lab, side.unused)
    apply_lut(state, side.lut)
    state.selection &= set(state.object_values())
    state.labels_changed(None if full else side.box)
