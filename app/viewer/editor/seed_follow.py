"""The seed layer follows the objects: when an edit moves an object's voxels, the grow seeds on
them move too, in the same undo step (:func:`commit`).

A seed says "this voxel is X" (or "background") to every later Grow (a seed voxel never changes
label).  An edit that changes a voxel and leaves a seed there that says otherwise is undone by
the next Grow — or, when a deleted object's value is used again (a new "liver" after deleting
the liver), its old seeds grow the new object.  So, as ``tagcast relabel`` / ``tagcast
islands`` do for a ``.seg.nrrd``'s seed layer:

* Delete: the object's seeds go (:func:`retarget` ``{value: 0}``);
* Merge: the merged objects' seeds grow the kept object (``{value: kept}``);
* an edit of voxels (paint and erase strokes, Split into objects, Keep largest, Remove small,
  the islands click, Logical operators, Margin, Hollow, Smoothing, Threshold, Scissors, Fill
  between) — :func:`follow_voxels`, on the voxels it changed: a seed of the object that lost the
  voxel goes when the voxel became background, and becomes the seed of the object that took it
  otherwise (a split piece, the object a Logical *add* grew into); any other seed on a voxel an
  object took (a background seed under a painted or thresholded object, a third object's) goes.

A voxel an accepted object lost that holds no seed after the edit is marked "cut from" it in
the same layer, one it gained "kept for" it (:mod:`tagcast.viewer.editor.cuts`): a later Grow
that re-grows the object keeps both as the edit left them.  Delete drops an object's markers,
Merge gives them to the kept object.

An object given seeds it did not have (a split piece, a painted object over another's seeds) is
settled as the edit left it, as an accepted one: the next Grow keeps its voxels rather than
flooding it from the few seeds it inherited.  Background seeds on voxels that became background,
and seeds of objects that did not own the voxel, stay as painted.  The seed layer is sparse:
only its painted voxels are read.
"""

from __future__ import annotations

import numpy as np
from tagcast.model import label_edits as le
from tagcast.model.state import ViewerState
from tagcast.viewer.editor import cuts
from tagcast.viewer.editor.history import PendingEdit, commit_together
from tagcast.viewer.editor.state import editor, seed_layer, seeds_touched


def retarget(state: ViewerState, mapping: dict) -> PendingEdit:
    """Give the seeds of each value of ``mapping`` ``{old value: new value}`` their new value
    (0: the seeds go), and its markers (cut from it, kept for it) the new value's (0: they go).  Returns the seed layer's :class:`PendingEdit` (commit it with the labels'
    step through :func:`commit`)."""
    mapping = {int(k): int(v) for k, v in mapping.items() if int(k) != int(v)}
    ed = editor(state)
    pending = PendingEdit(state, "seeds")
    if ed.seeds is None or not mapping:
        return pending
    at = np.flatnonzero(ed.seeds)
    targets = ed.seeds.ravel()[at].astype(np.int64)
    marker = cuts.is_marker(targets)
    of = np.where(marker, cuts.marker_object(targets), targets)   # a marker's object
    hit = np.isin(of, list(mapping))
    if not hit.any():
        return pending
    to = np.array([mapping[int(t)] for t in of[hit]], np.int64)
    code = np.where(cuts.is_kept(targets[hit]), cuts.kept_marker(to), cuts.cut_marker(to))
    new = np.where(marker[hit] & (to != 0), code, to)   # markers follow the object
    _write(state, pending, at[hit], new)
    return pending


def follow_voxels(state: ViewerState, box, before_ids: np.ndarray,
                  after_ids: np.ndarray | None = None, *, before_values=None) -> PendingEdit:
    """The seeds inside ``box`` after an edit changed the labels' compact IDs there from
    ``before_ids`` (in the value table ``before_values``; default: the table of now) to
    ``after_ids`` (default: the labels' IDs in ``box`` now).  On each voxel the edit changed:

    * it became background: a seed of the object that lost it goes (a background seed agrees;
      another object's correction seed stays);
    * it became object Y: a seed of the object that lost it becomes Y's; any other seed that is
      not Y's (a background seed, a third object's) goes — the edit is the user's newer word on
      the voxel (a background seed left under a painted or thresholded object made the next
      Grow carve the voxel out again);
    * an accepted object took it and no seed lies on it now: it is marked "kept for" that
      object, so it stays the object through later Grows; else an accepted object lost it and
      no seed lies on it now: it is marked "cut from" that object, so no later Grow gives it
      back (:mod:`tagcast.viewer.editor.cuts`); a marker the edit made untrue goes.

    Returns the seed layer's PendingEdit (commit it through :func:`commit`)."""
    ed = editor(state)
    pending = PendingEdit(state, "seeds")
    if ed.seeds is None or box is None:
        return pending
    lab = state.labels
    after_ids = lab.ids[box] if after_ids is None else after_ids
    table = lab.values if before_values is None else np.asarray(before_values)
    _follow_seeds(state, pending, box, before_ids, after_ids, table)
    _mark_cuts(state, pending, box, before_ids, after_ids, table)
    return pending


def _follow_seeds(state, pending, box, before_ids, after_ids, table) -> None:
    """The seeds (and cut markers) on the voxels the edit changed follow them (the rules of
    :func:`follow_voxels`); the layer is sparse: only its painted voxels are read."""
    ed = editor(state)
    lab = state.labels
    block = ed.seeds[box]
    local = np.flatnonzero(block)
    if not local.size:
        return
    targets = block.ravel()[local].astype(np.int64)
    was = table[before_ids.ravel()[local]].astype(np.int64)
    now = lab.values[after_ids.ravel()[local]].astype(np.int64)
    marker = cuts.is_marker(targets)
    changed = (was != now) & (targets != now) & ~marker
    lost = changed & (now == 0) & (targets == was)          # its own object lost the voxel
    taken = changed & (now != 0)                            # an object took the voxel
    # a marker the edit made untrue: a cut given back to its object, an addition taken from
    # it (the new marker, if any, is written next: _mark_cuts)
    of = cuts.marker_object(targets)
    stale = marker & (was != now) & np.where(cuts.is_cut(targets), of == now, of != now)
    moved = lost | taken | stale
    if not moved.any():
        return
    new = np.where(taken & (targets == was), now, 0)[moved]
    _write(state, pending, _flat_in_layer(ed, box, block.shape, local[moved]), new)


def _mark_cuts(state, pending, box, before_ids, after_ids, table) -> None:
    """Mark the voxels the edit took from or gave to accepted objects (:func:`cuts.markers_for`)."""
    ed = editor(state)
    if not ed.accepted:
        return
    lab = state.labels
    if table is lab.values or np.array_equal(table, lab.values):
        local = np.flatnonzero(before_ids != after_ids)
    else:
        local = np.flatnonzero(table[before_ids] != lab.values[after_ids])
    if not local.size:
        return
    was = table[before_ids.ravel()[local]].astype(np.int64)
    now = lab.values[after_ids.ravel()[local]].astype(np.int64)
    seeds_at = ed.seeds[box].ravel()[local]
    codes = cuts.markers_for(was, now, seeds_at, ed.accepted)
    mark = (codes != 0) & (codes != seeds_at)
    if mark.any():
        _write(state, pending, _flat_in_layer(ed, box, before_ids.shape, local[mark]), codes[mark])


def _flat_in_layer(ed, box, shape, local: np.ndarray) -> np.ndarray:
    """Flat indices in the whole seed layer of the flat indices ``local`` of a ``box`` block."""
    coords = np.unravel_index(local, shape)
    return np.ravel_multi_index(tuple(c + s.start for c, s in zip(coords, box)), ed.seeds.shape)


def commit(state: ViewerState, pendings, description: str):
    """Push the labels' step and the seed layer's as one undo step
    (:func:`~tagcast.viewer.editor.history.commit_together`); returns the Edit or None.  Objects
    that had no seeds and were given some by it are settled as this step left them (as if
    accepted by it: not re-grown by the next Grow until seeds are painted for them)."""
    edit = commit_together([p for p in pendings if p is not None], description)
    if edit is not None:
        ed = editor(state)
        for p in pendings:
            for v in getattr(p, "receivers", ()):
                ed.accepted[int(v)] = edit
    return edit


def _write(state: ViewerState, pending: PendingEdit, flat: np.ndarray, new: np.ndarray) -> None:
    """Set seed voxels ``flat`` (flat indices) to ``new`` as one change of ``pending``; the
    objects it gives their first seeds (none accepted yet) are noted as ``pending.receivers``."""
    ed = editor(state)
    gaining = {int(v) for v in np.unique(new[new > 0])} - set(ed.accepted)
    if gaining:            # which of them had no seeds at all: one pass over the sparse layer
        had = {int(v) for v in np.unique(ed.seeds.ravel()[np.flatnonzero(ed.seeds)])}
        pending.receivers = gaining - had
    coords = np.unravel_index(flat, ed.seeds.shape)
    box = tuple(slice(int(c.min()), int(c.max()) + 1) for c in coords)
    seed_layer(state, int(new.min(initial=0)))              # widened if a new value needs it
    layer = seed_layer(state, int(new.max(initial=0)))      # (markers are below every seed)
    before = layer[box].copy()
    layer.flat[flat] = new
    pending.add(le.LabelChange(box, before, layer[box].copy()), upload=False)
    seeds_touched(ed, box)
    ed.seeds_wiped += 1            # seeds may have gone: the 3D points are read again


def removed_and_moved(pending: PendingEdit) -> tuple[int, int]:
    """(seed voxels removed, seed voxels given another object) by ``pending``'s changes."""
    gone = moved = 0
    for change, _ in pending.changes:
        diff = change.before != change.after
        gone += int((diff & (change.after == 0)).sum())
        moved += int((diff & (change.after != 0)).sum())
    return gone, moved
