"""The seed layer follows the objects: when an edit moves an object's voxels, the grow seeds on
them move too, in the same undo step (:func:`tagcast.viewer.editor.history.commit_together`).

A seed of object X says "this voxel is X" to every later Grow (a seed voxel never changes
label).  An edit that takes a voxel from X and leaves its seed there is undone by the next Grow
that re-grows X — or, when X's value is used again (a new "liver" after deleting the liver),
the old seeds grow the new object.  So, as ``tagcast relabel`` / ``tagcast islands`` do for a
``.seg.nrrd``'s seed layer:

* Delete: the object's seeds go (:func:`retarget` ``{value: 0}``);
* Merge: the merged objects' seeds grow the kept object (``{value: kept}``);
* an edit of voxels (Split into objects, Keep largest, Remove small, the islands click, Logical
  operators, Margin, Hollow, Smoothing, Threshold, Scissors, Fill between): a seed of X on a
  voxel the edit took from X goes when the voxel became background, and becomes the seed of the
  object that took the voxel otherwise (a split piece, the object a Logical *add* grew into)
  (:func:`follow_voxels`).

Background seeds and seeds that did not lie on their own object's voxels stay as painted (a
correction seed is the user's word on that voxel).  The seed layer is sparse: only its painted
voxels are read.
"""

from __future__ import annotations

import numpy as np
from tagcast.model import label_edits as le
from tagcast.model.state import ViewerState
from tagcast.viewer.editor.history import PendingEdit
from tagcast.viewer.editor.state import editor, seed_layer, seeds_touched


def retarget(state: ViewerState, mapping: dict) -> PendingEdit:
    """Give the seeds of each value of ``mapping`` ``{old value: new value}`` their new value
    (0: the seeds go).  Returns the seed layer's :class:`PendingEdit` (not committed: the caller
    commits it together with the labels' step)."""
    mapping = {int(k): int(v) for k, v in mapping.items() if int(k) != int(v)}
    ed = editor(state)
    pending = PendingEdit(state, "seeds")
    if ed.seeds is None or not mapping:
        return pending
    at = np.flatnonzero(ed.seeds)
    targets = ed.seeds.ravel()[at]
    hit = np.isin(targets, list(mapping))
    if not hit.any():
        return pending
    new = np.array([mapping[int(t)] for t in targets[hit]], np.int64)
    _write(state, pending, at[hit], new)
    return pending


def follow_voxels(state: ViewerState, box, before_ids: np.ndarray,
                  after_ids: np.ndarray | None = None) -> PendingEdit:
    """The seeds inside ``box`` after an edit changed the labels' compact IDs there from
    ``before_ids`` to ``after_ids`` (default: the labels' IDs in ``box`` now), both in the value
    table of now: a seed of X on a voxel that was X and is not any more goes (the voxel became
    0) or becomes the seed of the voxel's new object.  Returns the seed layer's PendingEdit."""
    ed = editor(state)
    pending = PendingEdit(state, "seeds")
    if ed.seeds is None or box is None:
        return pending
    lab = state.labels
    after_ids = lab.ids[box] if after_ids is None else after_ids
    block = ed.seeds[box]
    local = np.flatnonzero(block)
    if not local.size:
        return pending
    targets = block.ravel()[local].astype(np.int64)
    was = lab.values[before_ids.ravel()[local]]
    now = lab.values[after_ids.ravel()[local]]
    moved = (targets > 0) & (was == targets) & (now != targets)
    if not moved.any():
        return pending
    # flat indices of the moved seeds in the whole layer
    coords = np.unravel_index(local[moved], block.shape)
    flat = np.ravel_multi_index(tuple(c + s.start for c, s in zip(coords, box)), ed.seeds.shape)
    _write(state, pending, flat, now[moved].astype(np.int64))
    return pending


def _write(state: ViewerState, pending: PendingEdit, flat: np.ndarray, new: np.ndarray) -> None:
    """Set seed voxels ``flat`` (flat indices) to ``new`` as one change of ``pending``."""
    ed = editor(state)
    shape = ed.seeds.shape
    coords = np.unravel_index(flat, shape)
    box = tuple(slice(int(c.min()), int(c.max()) + 1) for c in coords)
    layer = seed_layer(state, int(new.max(initial=0)))     # widened if a new value needs it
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
