"""The islands effect: split an object into its pieces, keep the largest, remove small ones,
keep or remove the piece under a click — each one undo step of the object's box.

Finding the pieces (scipy's connected-component labelling of the object's bounding box) is the
long part; in volumes of :data:`BACKGROUND_VOXELS` or more it runs on a thread with progress and
Cancel — the buttons and the click alike — as an :class:`~tagcast.viewer.editor.state.IslandsJob`,
and :func:`poll_islands` (every frame) applies the result, unless the labels changed meanwhile.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from tagcast.errors import TagcastError
from tagcast.model import label_edits as le
from tagcast.model.labels import has_object
from tagcast.model.state import ViewerState, label_value
from tagcast.viewer import disabled
from tagcast.viewer.actions import popup
from tagcast.viewer.editor.effect import Effect
from tagcast.viewer.editor import seed_follow
from tagcast.viewer.editor.history import PendingEdit
from tagcast.viewer.fine_levels import check_editable
from tagcast.viewer.editor.state import (
    ISLAND_CLICK,
    EditorState,
    IslandsJob,
    Tool,
    add_value,
    checked_choice,
    editor,
    lut_row,
    no_preview,
    previewing,
)
from tagcast.wording import count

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
    # before the pieces are looked for: in a brick-cache scene the search ran, said 'finding the
    # pieces of 1...', and only its result was refused
    check_editable(state)
    value = label_value(value)
    lab, ed = _object_labels(state, value)
    if ed.islands_job is not None and ed.islands_job.running:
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
    def run(progress, cancel):
        progress(0.05)
        return le.islands(lab.ids, c, connectivity=conn)

    job = IslandsJob(fn=run, op=op, value=value, labels=lab,
                     labels_revision=state.labels_revision, ijk=ijk).start()
    state.editor.islands_job = job
    state.status = f"finding the pieces of {value}..."
    return job


def poll_islands(state: ViewerState) -> bool:
    """Every frame: apply a finished background islands operation (True when it did)."""
    ed = state.editor
    if ed is None or ed.islands_job is None or not ed.islands_job.done:
        return False
    job = ed.islands_job
    ed.islands_job = None
    if job.stopped:
        state.status = "islands cancelled"
    elif job.error:
        state.error = job.error
    elif state.labels is not job.labels or state.labels_revision != job.labels_revision:
        state.status = "islands result dropped: the labels changed while it ran"
    elif job.ijk is not None:
        _apply_click(state, job.op, job.value, job.ijk, job.result)
        return True
    else:
        _apply_islands(state, job.op, job.value, job.result)
        return True
    return False


def _apply_islands(state: ViewerState, op: str, value: int, found):
    lab, ed = state.labels, editor(state)
    c = lab.compact_of(value)
    pending = PendingEdit(state)
    sizes = found[2]
    name = lut_row(state, value).name
    if op == "keep_largest":
        change = le.keep_largest_island(lab.ids, c, found=found)
        pending.add(change)
        _commit_with_seeds(state, pending, change, f"keep the largest piece of {value}")
        state.status = (f"{name}: one piece, nothing removed" if len(sizes) < 2 else
                        f"{name}: kept the largest piece, removed {count(len(sizes) - 1, 'piece')} "
                        f"({count(int(sizes[1:].sum()), 'voxel')})")
        return None
    if op == "remove_small":
        change = le.remove_small_islands(lab.ids, c, ed.min_voxels, found=found)
        pending.add(change)
        _commit_with_seeds(state, pending, change,
                           f"remove pieces of {value} under {ed.min_voxels} voxels")
        small = sizes[sizes < ed.min_voxels]
        state.status = (f"{name}: no piece under {count(ed.min_voxels, 'voxel')}" if not small.size else
                        f"{name}: removed {count(small.size, 'piece')} under "
                        f"{count(ed.min_voxels, 'voxel')} ({count(int(small.sum()), 'voxel')})")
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
        pending.lut(v, replace(lut_row(state, v), name=le.piece_name(base.name, n), mode=base.mode))
    _commit_with_seeds(state, pending, change, f"split {value} into islands")
    result = [(v, n) for v, (_, n) in zip(new_values, made)]
    state.status = _split_status(base.name, value, sizes, result, ed.min_voxels)
    return result


def _commit_with_seeds(state: ViewerState, pending: PendingEdit, change, description: str):
    """Commit ``pending`` with the seed layer following ``change`` (a piece's seeds become the
    new object's — settled as split, not re-grown — a removed piece's go, as ``tagcast islands``
    does to a .seg.nrrd's seeds) in the same undo step; returns the Edit or None."""
    seeds = (seed_follow.follow_voxels(state, change.box, change.before, change.after)
             if change is not None else None)
    return seed_follow.commit(state, [pending, seeds], description)


def _split_status(name: str, value: int, sizes, made, min_voxels: int) -> str:
    """What Split did, with the new objects' values and names: "kidney_left split into 3
    objects: 3 kidney_left (900 voxels), 8 kidney_left 2 (64), 9 kidney_left 3 (8)"."""
    if not sizes.size:
        return f"{name}: no voxels, nothing to split"
    if not made:
        return f"{name}: one piece, nothing split"
    pieces = [f"{value} {name} ({count(int(sizes[0]), 'voxel')})"]
    pieces += [f"{v} {le.piece_name(name, n)} ({voxels})" for n, (v, voxels) in enumerate(made, start=2)]
    shown = ", ".join(pieces[:4]) + (f", and {len(pieces) - 4} more" if len(pieces) > 4 else "")
    small = sizes[1:][sizes[1:] < min_voxels]
    dropped = (f"; {count(small.size, 'piece')} under {count(min_voxels, 'voxel')} removed "
               f"({count(int(small.sum()), 'voxel')})") if small.size else ""
    return f"{name} split into {len(pieces)} objects: {shown}{dropped}"


def island_click(state: ViewerState, ijk, *, background: bool | None = None):
    """The islands tool's click: keep (or remove) the piece under voxel ``ijk``.  Returns
    whether it changed the labels, or the job when it runs in the background (volumes of
    ``BACKGROUND_VOXELS`` or more, as the buttons)."""
    check_editable(state)
    ed = editor(state)
    lab = state.labels
    ijk = tuple(int(v) for v in ijk)
    if lab is None or not int(lab.ids[ijk]):
        state.status = "no object under the click"
        return False
    value = int(lab.values[int(lab.ids[ijk])])
    lab, ed = _object_labels(state, value)
    if ed.islands_job is not None and ed.islands_job.running:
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
    pending = PendingEdit(state)
    change = None
    if not np.array_equal(before, lab.ids[box]):
        change = le.LabelChange(box, before, lab.ids[box].copy())
        pending.add(change)
    what = op.split("_", 1)[1]
    changed = _commit_with_seeds(state, pending, change, f"{what} the piece at {ijk}") is not None
    state.status = _click_status(lut_row(state, value).name, op, ijk, int(piece.sum()),
                                 int(((before == c) & ~piece).sum()), changed)
    return changed


def _click_status(name: str, op: str, ijk, piece: int, others: int, changed: bool) -> str:
    """The islands click's own status line (it replaced nothing before: the last delete's
    line stayed).  Voxels 1-based, as the readout shows them."""
    at = "(" + ", ".join(str(i + 1) for i in ijk) + ")"
    if not changed:
        return f"{name}: one piece, nothing removed"
    if op == "click_keep":
        return (f"{name}: kept the piece at voxel {at} ({count(piece, 'voxel')}), removed "
                f"{count(others, 'voxel')}")
    return f"{name}: removed the piece at voxel {at} ({count(piece, 'voxel')})"


def _object_labels(state: ViewerState, value: int):
    no_preview(state)
    lab = state.labels
    if not has_object(lab, value):
        raise TagcastError(f"no object with label {value}")
    return lab, editor(state)


# ---- settings ------------------------------------------------------------------------------------
def set_connectivity(state: ViewerState, connectivity: int) -> None:
    """Which voxels touch: 6 (faces), 18 (and edges) or 26 (and corners)."""
    if int(connectivity) not in le.CONNECTIVITY:
        raise TagcastError(f"connectivity {connectivity!r}: use one of "
                           f"{', '.join(map(str, le.CONNECTIVITY))}")
    editor(state).connectivity = int(connectivity)


def set_min_voxels(state: ViewerState, n: int) -> None:
    """The smallest piece kept by Split and Remove small (negative counts as 0)."""
    editor(state).min_voxels = max(0, int(n))


def set_island_click(state: ViewerState, what: str) -> None:
    """What the Islands tool's click does: ``keep`` or ``remove`` the piece under it."""
    editor(state).island_click = checked_choice(what, ISLAND_CLICK, "island click")


# ---- the effect ----------------------------------------------------------------------------------
class IslandsEffect(Effect):
    """The Islands tool: a click keeps or removes the piece under it; the buttons of its section
    split, keep the largest or remove small pieces of the brush's object."""

    tool = Tool.ISLANDS
    label = "Islands (click)"
    section = "islands"

    def press(self, state: ViewerState, ijk, *, plane_axis: int | None) -> None:
        """The click is the apply step (one undo step, or a background job that makes it)."""
        if ijk is not None:
            island_click(state, ijk)

    def poll(self, state: ViewerState, *, grower_factory=None) -> None:
        poll_islands(state)

    def draw_options(self, ui, imgui, st: ViewerState, ed: EditorState) -> None:
        """Connectivity, min voxels, the three operations, the click's choice."""
        for conn in le.CONNECTIVITY:
            if imgui.radio_button(f"{conn}-connected", ed.connectivity == conn):
                popup.report(st, set_connectivity, conn)
            ui._rect(imgui, f"edit:conn{conn}")
            imgui.same_line()
        imgui.set_next_item_width(120)
        changed, n = imgui.input_int("min voxels", ed.min_voxels)
        ui._rect(imgui, "edit:min_voxels")
        if changed:
            popup.report(st, set_min_voxels, n)
        why = disabled.first(disabled.PREVIEW if previewing(st) else None,
                             "finding the pieces: wait for it, or Cancel it"
                             if ed.islands_job is not None else None,
                             disabled.object_missing(st, ed))
        disabled.begin(imgui, why)
        if imgui.button("Split into objects"):
            popup.report(st, split_islands, ed.value)
        ui._rect(imgui, "edit:split")
        disabled.explain(imgui, ui.panel, why, "edit:split")
        imgui.same_line()
        if imgui.button("Keep largest"):
            popup.report(st, keep_largest, ed.value)
        ui._rect(imgui, "edit:keep_largest")
        disabled.explain(imgui, ui.panel, why, "edit:keep_largest")
        imgui.same_line()
        if imgui.button("Remove small"):
            popup.report(st, remove_small, ed.value)
        ui._rect(imgui, "edit:remove_small")
        disabled.end(imgui, ui.panel, why, "edit:remove_small", line=True)
        if ed.islands_job is not None:
            job = ed.islands_job
            imgui.progress_bar(job.fraction, imgui.ImVec2(-90, 0), "finding the pieces")
            imgui.same_line()
            if imgui.button("Cancel##islands"):
                job.cancel()
            ui._rect(imgui, "edit:cancel_islands")
        imgui.text("click (Islands tool):")
        for what in ISLAND_CLICK:
            imgui.same_line()
            if imgui.radio_button(f"{what} the piece", ed.island_click == what):
                popup.report(st, set_island_click, what)
            ui._rect(imgui, f"edit:click_{what}")
