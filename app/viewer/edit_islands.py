"""Islands in the viewer: split an object into its pieces, keep the largest, remove small ones,
keep or remove the piece under a click — each one undo step of the object's box.

Finding the pieces (scipy's connected-component labelling of the object's bounding box) is the
long part; in volumes of :data:`BACKGROUND_VOXELS` or more it runs on a thread with progress and
Cancel — the buttons and the click alike — and :func:`poll_islands` (every frame) applies the
result, unless the labels changed meanwhile.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from tagcast.errors import TagcastError
from tagcast.model import label_edits as le
from tagcast.model.state import ViewerState, label_value
from tagcast.viewer.edit_history import PendingEdit as _Pending
from tagcast.viewer.edit_history import has_object
from tagcast.viewer.editing import add_value, editor, lut_row

ISLAND_OPS = ("split", "keep_largest", "remove_small")
# Volumes this big find the pieces on a thread.  `python3 -m benchmarks.islands_ui_bench`
# (2 shared cores, load ~4.7): the worst case — one object over the whole box in ~10^5
# pieces — keeps the UI thread 0.33-0.49 s CPU at 199³ (just under the old 8 M threshold: a
# visible freeze) and 0.03-0.09 s at 99³; so from 1 M voxels (100³) on every operation goes to
# the background, and what stays on the UI thread takes at most ~0.1 s.
BACKGROUND_VOXELS = 1_000_000


def split_islands(state: ViewerState, value: int, *, background: bool | None = None):
    """Split an object into its pieces: the largest keeps the value, each further piece of at
    least ``min_voxels`` becomes a new object "NAME 2", "NAME 3"…, smaller pieces become 0.
    Returns ``[(new value, voxels), …]``, or the job when it runs in the background."""
    return islands_op(state, "split", value, background=background)


def keep_largest(state: ViewerState, value: int, *, background: bool | None = None):
    """Only the largest piece of the object stays."""
    return islands_op(state, "keep_largest", value, background=background)


def remove_small(state: ViewerState, value: int, *, background: bool | None = None):
    """Pieces of the object under ``min_voxels`` voxels become 0."""
    return islands_op(state, "remove_small", value, background=background)


def islands_op(state: ViewerState, op: str, value: int, *, background: bool | None = None):
    """Run an islands operation on object ``value``.  Finding the pieces (the connected-component
    labelling) is the long part: in volumes of ``BACKGROUND_VOXELS`` or more (or with
    ``background=True``) it runs on a thread with Cancel, and :func:`poll_islands` applies the
    result if the labels did not change meanwhile; otherwise it happens here and now."""
    if op not in ISLAND_OPS:
        raise TagcastError(f"unknown islands operation {op!r}; use one of {', '.join(ISLAND_OPS)}")
    value = label_value(value)
    lab, ed = _object_labels(state, value)
    if ed.islands_job is not None and ed.islands_job[0].running:
        raise TagcastError("an islands operation is still running; wait for it or cancel it")
    c = lab.compact_of(value)
    conn = ed.connectivity
    if background is None:
        # the labelling scans the object's bounding box, which can be the whole volume
        background = int(lab.ids.size) >= BACKGROUND_VOXELS
    if not background:
        return _apply_islands(state, op, value, le.islands(lab.ids, c, connectivity=conn))
    return _start(state, op, value, lab, c, conn)


def _start(state: ViewerState, op: str, value: int, lab, c: int, conn: int, ijk=None):
    from tagcast.viewer.grow_preview import GrowJob

    def run(progress, cancel):
        progress(0.05)
        return le.islands(lab.ids, c, connectivity=conn)

    job = GrowJob(run).start()
    state.editor.islands_job = (job, op, value, lab, state.labels_revision, ijk)
    state.status = f"finding the pieces of {value}..."
    return job


def poll_islands(state: ViewerState) -> bool:
    """Every frame: apply a finished background islands operation (True when it did)."""
    ed = state.editor
    if ed is None or ed.islands_job is None or not ed.islands_job[0].done:
        return False
    job, op, value, lab, revision, ijk = ed.islands_job
    ed.islands_job = None
    if job.stopped:
        state.status = "islands cancelled"
    elif job.error:
        state.error = job.error
    elif state.labels is not lab or state.labels_revision != revision:
        state.status = "islands result dropped: the labels changed while it ran"
    elif ijk is not None:
        _apply_click(state, op, value, ijk, job.result)
        return True
    else:
        _apply_islands(state, op, value, job.result)
        return True
    return False


def _apply_islands(state: ViewerState, op: str, value: int, found):
    lab, ed = state.labels, editor(state)
    c = lab.compact_of(value)
    pending = _Pending(state)
    sizes = found[2]
    name = lut_row(state, value).name
    if op == "keep_largest":
        pending.add(le.keep_largest_island(lab.ids, c, found=found))
        pending.commit(f"keep the largest piece of {value}")
        state.status = (f"{name}: one piece, nothing removed" if len(sizes) < 2 else
                        f"{name}: kept the largest piece, removed {len(sizes) - 1} pieces "
                        f"({int(sizes[1:].sum())} voxels)")
        return None
    if op == "remove_small":
        pending.add(le.remove_small_islands(lab.ids, c, ed.min_voxels, found=found))
        pending.commit(f"remove pieces of {value} under {ed.min_voxels} voxels")
        small = sizes[sizes < ed.min_voxels]
        state.status = (f"{name}: no piece under {ed.min_voxels} voxels" if not small.size else
                        f"{name}: removed {small.size} pieces under {ed.min_voxels} voxels "
                        f"({int(small.sum())} voxels)")
        return None
    n_new = int(np.sum(sizes[1:] >= ed.min_voxels))
    top = max([int(v) for v in lab.values] + list(state.lut.entries))
    new_values = list(range(top + 1, top + 1 + n_new))
    new_compact = [add_value(state, v) for v in new_values]   # appended: no ID rewrite
    c = lab.compact_of(value)     # (unless unused slots were dropped to make room)
    change, made = le.split_islands(lab.ids, c, new_compact, min_voxels=ed.min_voxels, found=found)
    pending.add(change)
    base = lut_row(state, value)
    for n, (v, _) in enumerate(zip(new_values, made), start=2):
        pending.lut(v, replace(lut_row(state, v), name=f"{base.name} {n}", mode=base.mode))
    pending.commit(f"split {value} into islands")
    state.status = f"{base.name}: {1 + len(made)} pieces kept" if sizes.size else ""
    return [(v, n) for v, (_, n) in zip(new_values, made)]


def island_click(state: ViewerState, ijk, *, background: bool | None = None):
    """The islands tool's click: keep (or remove) the piece under voxel ``ijk``.  Returns
    whether it changed the labels, or the job when it runs in the background (volumes of
    ``BACKGROUND_VOXELS`` or more, as the buttons)."""
    ed = editor(state)
    lab = state.labels
    ijk = tuple(int(v) for v in ijk)
    if lab is None or not int(lab.ids[ijk]):
        state.status = "no object under the click"
        return False
    value = int(lab.values[int(lab.ids[ijk])])
    lab, ed = _object_labels(state, value)
    if ed.islands_job is not None and ed.islands_job[0].running:
        raise TagcastError("an islands operation is still running; wait for it or cancel it")
    c = lab.compact_of(value)
    if background is None:
        background = int(lab.ids.size) >= BACKGROUND_VOXELS
    if background:
        return _start(state, f"click_{ed.island_click}", value, lab, c, ed.connectivity, ijk)
    return _apply_click(state, f"click_{ed.island_click}", value, ijk,
                        le.islands(lab.ids, c, connectivity=ed.connectivity))


def _apply_click(state: ViewerState, op: str, value: int, ijk, found) -> bool:
    """Keep (``click_keep``) or remove (``click_remove``) the piece of ``found`` under ``ijk``."""
    lab = state.labels
    c = lab.compact_of(value)
    box, pieces, _ = found
    local = tuple(i - s.start for i, s in zip(ijk, box))
    piece = pieces == pieces[local]
    before = lab.ids[box].copy()
    if op == "click_keep":
        lab.ids[box][(before == c) & ~piece] = 0
    else:
        lab.ids[box][piece] = 0
    pending = _Pending(state)
    if not np.array_equal(before, lab.ids[box]):
        pending.add(le.LabelChange(box, before, lab.ids[box].copy()))
    what = op.split("_", 1)[1]
    return pending.commit(f"{what} the piece at {ijk}") is not None


def _object_labels(state: ViewerState, value: int):
    from tagcast.viewer import grow_preview

    if grow_preview.active(state):
        raise TagcastError("accept or discard the grow preview first")
    lab = state.labels
    if not has_object(lab, value):
        raise TagcastError(f"no object with label {value}")
    return lab, editor(state)
