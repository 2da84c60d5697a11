"""Grow from seeds in the viewer: a background job, a live preview, then Accept or Discard.

Part of the seeds effect (:mod:`tagcast.viewer.editor.seeds`).  The seeds are the editor's own
layer (:attr:`~tagcast.viewer.editor.state.EditorState.seeds`, file label values,
``BACKGROUND_SEED`` for background).  :func:`start` copies them and runs ``SeedGrower.grow``
(:mod:`tagcast.segmentation.grow`; one grower per volume, so a re-grow after one more stroke is
incremental) on a thread with progress and Cancel.  :func:`poll` (every frame) shows a finished
result as a **preview**: the grown labels are written into ``state.labels`` in place — only the
box where they differ from what is shown, so the frame uploads only that box (the renderer's
region upload) — while a copy of the labels from before waits aside.  :func:`accept` makes the
preview one undoable region step (nothing to upload); :func:`discard` writes the labels from
before back into the box that differs.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from tagcast.errors import TagcastError
from tagcast.model import labels as label_table
from tagcast.model.label_edits import bbox
from tagcast.model.labels import LabelVolume
from tagcast.viewer.fine_levels import check_editable
from tagcast.model.lut import LookupTable
from tagcast.model.state import Edit, ViewerState
from tagcast.viewer.editor import cuts
from tagcast.viewer.editor.history import RegionSide
from tagcast.viewer.editor.state import (
    BACKGROUND_SEED,
    OPENED,
    GrowJob,
    GrowPreview,
    editor,
    ensure_labels,
    lut_row,
    previewing,
    reference,
)
from tagcast.wording import count


def active(state: ViewerState) -> bool:
    """Whether a grow preview is on show (label edits wait for Accept or Discard)."""
    return previewing(state)


def methods() -> tuple[tuple[str, ...], str | None]:
    """(the grow methods, the default) of ``tagcast.segmentation.grow``; ((), None) without it."""
    try:
        from tagcast.segmentation import grow
    except ImportError:
        return (), None
    return tuple(getattr(grow, "METHODS", ())), getattr(grow, "DEFAULT_METHOD", None)


def _grower(state: ViewerState, factory=None):
    """The SeedGrower of the current volume (made once per volume: its features are reused)."""
    ed = editor(state)
    data = state.volume.data
    # The grower's features belong to one image array: it is recognised by a weak reference,
    # not by id(), which a new scene's array can reuse once the old one is freed.
    key = (data.shape, tuple(state.volume.spacing), factory, ed.grow_method)
    made_for = ed.grower_data() if ed.grower_data is not None else None
    if ed.grower is None or ed.grower_key != key or made_for is not data:
        kw = {}
        if factory is None:
            from tagcast.segmentation.grow import SeedGrower as factory
        if ed.grow_method is not None:
            kw["method"] = ed.grow_method
        ed.grower = factory(state.volume.data, spacing=tuple(state.volume.spacing), **kw)
        ed.grower_key, ed.grower_data = key, reference(data)
    return ed.grower


def grow_inputs(state: ViewerState):
    """(seeds in label values, background value or None, existing labels in file values or None)
    for the grower — the labels from before the preview, never the preview itself.  The seeds of
    settled (accepted, untouched) objects are left out: :func:`grow_call` hands them to the
    grower as model-only seeds instead."""
    seeds, background, labels, settled, _, _ = _inputs(state)
    return _without(seeds, settled), background, labels


def _without(seeds: np.ndarray, settled) -> np.ndarray:
    """``seeds`` with the seeds of the ``settled`` objects removed."""
    if len(settled):
        seeds = np.where(np.isin(seeds, list(settled)), 0, seeds).astype(seeds.dtype)
    return seeds


def grow_call(state: ViewerState, *, barrier: bool = True):
    """(seeds, keyword arguments) of ``SeedGrower.grow`` for the current seeds: the settled
    objects keep their voxels (locked as kept labels) while their seeds still count for the
    object models (``model_only``), so a correction after Accept is grown against models that
    know the accepted objects — as a fresh Grow of every seed would be.  ``kw["cuts"]`` is not
    the grower's: (flat indices, values) of the voxels it keeps as they are — cut from the
    objects it re-grows, added to accepted objects since their Accept — locked in ``labels``
    under a value no seed has; :func:`keep_cuts` puts their values back into the result
    (:mod:`tagcast.viewer.editor.cuts`).  With ``barrier`` and a grow method that honours one
    (:data:`tagcast.segmentation.grow.BARRIER_METHODS`), the voxels cut from a re-grown object
    V are not locked but barred for V alone (``kw["barrier"]``): V never takes them back, a new
    object, a neighbour or the background may."""
    seeds, background, labels, settled, kept, bar = _inputs(state, barrier=barrier)
    kw = {"background": background, "labels": labels, "model_only": tuple(settled),
          "cuts": kept}
    if bar is not None:
        kw["barrier"] = bar
    return seeds, kw


def keep_cuts(result: np.ndarray, kept) -> np.ndarray:
    """``result`` (a grow of :func:`grow_call`'s inputs) with the cut voxels it kept locked
    holding their values again (in place; also with ``overwrite``, where nothing was locked)."""
    at, values = kept
    if at.size:
        result = np.ascontiguousarray(result)
        result.reshape(-1)[at] = values
    return result


def full_grow(state: ViewerState, grower) -> np.ndarray:
    """What Grow gives for the current seeds on ``grower`` (a SeedGrower of the volume): a full
    flood of :func:`grow_call`'s inputs, cuts kept — the reference the live re-grow equals."""
    from tagcast.segmentation.grow import SeedGrower

    seeds, kw = grow_call(state, barrier=isinstance(grower, SeedGrower))
    kept = kw.pop("cuts")
    if hasattr(grower, "reset_front"):
        grower.reset_front()
    return keep_cuts(grower.grow(seeds, **kw), kept)


def takes_barrier(method) -> bool:
    """Whether grow ``method`` (None: the default) keeps one object out of its cut voxels
    while the others may take them (else the editor locks the cuts for every object)."""
    from tagcast.segmentation.grow import BARRIER_METHODS, DEFAULT_METHOD

    return (method or DEFAULT_METHOD) in BARRIER_METHODS


def _inputs(state: ViewerState, *, barrier: bool = False):
    ed = editor(state)
    seeds = ed.seeds
    base = ed.preview.original if ed.preview is not None else state.labels
    gone = label_table.unused(base)       # deleted or merged objects: their seeds do not grow
    if seeds is not None and gone:
        at = np.flatnonzero(seeds)                          # seeds are sparse: only they are read
        drop = at[np.isin(seeds.ravel()[at], list(gone))]
        if drop.size:
            seeds = seeds.copy()
            seeds.ravel()[drop] = 0
    if seeds is None or not np.any(seeds > 0):       # cut markers (< BACKGROUND_SEED) are no seeds
        raise TagcastError("nothing to grow: paint seeds for at least one object first (Seeds "
                           "tool, g), and background seeds around it")
    known = [0] if base is None else [int(v) for v in base.values]
    top = max(known + [int(seeds.max()), *state.lut.entries])
    # a copy (background seeds get a real value) in the smallest dtype that holds every value
    dtype = np.int16 if top + 1 < 2**15 else (np.int32 if top + 1 < 2**31 else np.int64)
    out = cuts.without_markers(seeds).astype(dtype)
    # seeds of accepted objects with no new strokes since, all inside the object: it stays as
    # accepted (its voxels are kept labels that wall the front in) instead of being re-grown
    settled = _settled_values(state, seeds, base)
    if not np.any((out != 0) & (seeds != BACKGROUND_SEED) & ~np.isin(seeds, settled)):
        raise TagcastError("nothing new to grow: every seeded object is accepted as it is; paint "
                           "seeds for a new object, or correction seeds for one to re-grow")
    background = None
    if np.any(seeds == BACKGROUND_SEED):
        background = top + 1
        out[seeds == BACKGROUND_SEED] = background
    labels = None
    if base is not None and len(base.values) > 1:
        from tagcast.model.labels import smallest_int_dtype

        # file values in the smallest dtype (original() gives int64 for editor-made labels)
        dtype = smallest_int_dtype(int(base.values.min()), int(base.values.max()))
        labels = base.values.astype(dtype)[base.ids]
        # a seed on a kept voxel of another object (one without seeds, which the grower keeps
        # locked) would be dropped: the voxel is the seed's, so it is freed for it
        labels.ravel()[_seeds_on_others(seeds, base)[0]] = 0
    growing = _object_seed_values(seeds) - set(settled)
    bar = None
    if barrier and takes_barrier(ed.grow_method):   # only V is kept out of V's cuts
        bar, locking = cuts.barrier_of(seeds, growing, out.dtype), ()
    else:                                           # every object is kept out of them
        locking = growing
    labels, kept = _lock_cuts(seeds, base, labels, locking, top, cuts.kept_voxels(seeds))
    return out, background, labels, settled, kept, bar


def _lock_cuts(seeds: np.ndarray, base, labels, growing, top: int, added=None):
    """(labels, (flat indices, values)): the voxels cut from the objects this grow re-grows
    (``growing``: seeded, not settled), and ``added`` (flat indices, objects: the voxels added
    to accepted objects since their Accept), locked in ``labels`` under ``top + 2`` — a value
    no seed or background has, so the grower keeps them and no object grows into them — and
    the values they keep (:func:`keep_cuts` writes them back: a cut voxel its value now, an
    added one its object, also where the grow goes over other objects).  Added voxels are not
    grown from: on the shared CT's liver, 150 voxels painted on after Accept then re-grown as
    seeds let the liver spread (Dice 0.846 → 0.796); locked, 0.846 (docs/walk-ct-tools.md)."""
    at = cuts.locked_cuts(seeds, growing)
    now = (np.zeros(at.size, np.int64) if base is None
           else base.values[base.ids.ravel()[at]].astype(np.int64))
    if added is not None and added[0].size:
        at, now = np.concatenate([at, added[0]]), np.concatenate([now, added[1]])
    if not at.size:
        return labels, (at, now)
    from tagcast.model.labels import smallest_int_dtype

    wall = top + 2
    if labels is None:
        labels = np.zeros(seeds.shape, smallest_int_dtype(0, wall))
    elif np.iinfo(labels.dtype).max < wall:
        labels = labels.astype(smallest_int_dtype(int(labels.min()), wall))
    labels.reshape(-1)[at] = wall
    return labels, (at, now)


def _seeds_on_others(seeds: np.ndarray, base) -> tuple[np.ndarray, set[int]]:
    """(flat indices of the seed voxels that lie on another object's voxels, those objects'
    values) — corrections painted over an object (seeds are sparse: only they are read)."""
    at = np.flatnonzero(seeds)
    at = at[seeds.ravel()[at] >= BACKGROUND_SEED]          # cut markers correct nothing
    under = base.values[base.ids.ravel()[at]]
    wrong = (under != 0) & (under != seeds.ravel()[at])
    return at[wrong], {int(v) for v in np.unique(under[wrong])}


def _settled_values(state: ViewerState, seeds: np.ndarray, base) -> list[int]:
    """Objects whose seeds need no grow: accepted from a grow that is still done (not undone)
    and not touched by a seed stroke since (``regrow_values``), and no seed of another object or
    of the background lies on their voxels.  They keep their voxels, paint edits made after the
    Accept included."""
    ed = editor(state)
    if base is None or not ed.accepted:
        return []
    done = {id(e) for e in state.history.undo_stack}
    corrected = _seeds_on_others(seeds, base)[1]   # another object's or background seeds on it
    painted = _object_seed_values(seeds)           # once: it reads the whole seed layer
    return [v for v, edit in ed.accepted.items()
            if (edit is OPENED or id(edit) in done) and v not in ed.regrow_values
            and v in base.values and v in painted and v not in corrected]


def pending_values(state: ViewerState) -> list[int]:
    """The objects a Grow now would grow (seeded, not settled as accepted) — with a preview on
    show, the ones it grows (an autosave records them: :mod:`tagcast.viewer.autosave`)."""
    ed = editor(state)
    if ed.seeds is None:
        return []
    base = ed.preview.original if ed.preview is not None else state.labels
    return sorted(_object_seed_values(ed.seeds) - set(_settled_values(state, ed.seeds, base)))


def _object_seed_values(seeds: np.ndarray) -> set[int]:
    """The object values painted in the seed layer (not background; seeds are sparse, so the
    unique of the painted voxels is cheap)."""
    return {int(v) for v in np.unique(seeds[seeds > 0])}


def no_edges(state: ViewerState) -> str | None:
    """Why no grow can run on the open scan (None: it can) — a scan of one value has no edges
    to follow: ``tagcast grow``'s rule (:func:`~tagcast.segmentation.grow.no_edges_reason`) on
    the volume's value range (computed once per volume)."""
    from tagcast.segmentation.grow import no_edges_reason

    return None if state.volume is None else no_edges_reason(*state.volume.value_range())


def start(state: ViewerState, *, factory=None, exact: bool = True) -> GrowJob:
    """Start a grow from the current seeds on a thread (a running one is cancelled first).

    ``exact`` (Grow): a full flood, the result a fresh grower gives for these seeds.  Without
    it (the live re-grow after a stroke) the grower may continue its last front — fast, but
    its object models are the ones fitted before the stroke — and :func:`needs_exact_follow_up`
    then asks for the exact grow that replaces it.  ``factory`` builds the grower
    (``SeedGrower`` by default; tests pass a stand-in)."""
    ed = editor(state)
    if state.volume is None:
        raise TagcastError("open a volume before growing")
    if no_edges(state) is not None:
        raise TagcastError(no_edges(state))
    check_editable(state)     # a brick-cache scene's labels are a coarse level: no grow into them
    if ed.job is not None and ed.job.running:
        # one grower, one thread: the old run stops at its next cancel check (≤ 1 s) first
        ed.job.cancel()
        if not ed.job.wait(5.0):
            raise TagcastError("the previous grow does not stop; try again in a moment")
    grower = _grower(state, factory)
    from tagcast.segmentation.grow import SeedGrower

    seeds, kw = grow_call(state, barrier=isinstance(grower, SeedGrower))
    background, labels, kept = kw.pop("background"), kw.pop("labels"), kw.pop("cuts")
    alone = _alone(seeds, background)
    settled = tuple(int(v) for v in kw["model_only"])
    regrown = _regrown(state, settled)
    barred = "barrier" in kw
    kept_cuts = (cuts.barred_counts(kw["barrier"]) if barred
                 else _kept_counts(ed.seeds, kept[0]))
    kept_added = {v: n for v, n in cuts.kept_counts(ed.seeds).items() if v in regrown}
    if not isinstance(grower, SeedGrower):   # a stand-in (tests): the seeds without the settled
        seeds, kw = _without(seeds, kw.pop("model_only")), {}   # objects', no model_only
    if ed.grow_overwrite:
        kw["overwrite"] = True

    job = GrowJob(fn=None, seeds_revision=ed.seeds_revision, exact=exact, alone=alone,
                  regrown=regrown, settled=settled, kept_cuts=kept_cuts, kept_added=kept_added,
                  cuts_barred=barred)

    def run(progress, cancel):
        if exact and hasattr(grower, "reset_front"):
            grower.reset_front()
        out = grower.grow(seeds, background=background, labels=labels, progress=progress,
                          cancel=cancel, **kw)
        job.incremental = bool(getattr(grower, "last_was_incremental", False))
        return keep_cuts(out, kept)

    job.fn = run
    if isinstance(grower, SeedGrower):
        job.note = compile_note(ed.grow_method)
    ed.job = job.start()
    state.status = "growing from the seeds..." + (
        f" ({job.note}: up to a few minutes, once; later grows load them)" if job.note else "")
    return ed.job


def compile_note(method=None) -> str:
    """'first grow: compiling kernels' when numba's cache lacks some of the kernels a grow of
    ``method`` (None: the default) compiles for this tagcast (the first Grow after installing),
    else ''.  The CT walk (docs/walk-session10.md): in a fresh install the first Grow sat at
    "grow 25%" for 2.5 minutes with no word why (``tagcast grow`` says so on a terminal; the
    viewer said nothing).  Reads the cache's index files only."""
    from tagcast import _numba_cache
    from tagcast.cli.compile_notice import grow_kernels

    return "first grow: compiling kernels" if _numba_cache.uncached(grow_kernels(method)) else ""


def bar_label(job) -> str:
    """The grow bar's text: ``grow 25%``, with the job's note when it has one."""
    text = f"grow {job.fraction * 100:.0f}%"
    return f"{text}: {job.note}" if getattr(job, "note", "") else text


def _regrown(state: ViewerState, settled) -> tuple[int, ...]:
    """The objects ever accepted (grown and accepted, opened with their seeds, or settled by
    an edit) that this grow re-grows from their seeds rather than keeping: not ``settled`` —
    their seeds changed, another object's or the background's seeds lie on their voxels, or the
    Accept that settled them was undone."""
    ed = editor(state)
    base = ed.preview.original if ed.preview is not None else state.labels
    if base is None or not ed.accepted:
        return ()
    # only objects with voxels now have something to lose (one pass over the IDs, at Grow)
    counts = np.bincount(base.ids.ravel(), minlength=len(base.values))[:len(base.values)]
    holding = {int(v) for v in base.values[counts > 0]}
    return tuple(int(v) for v in ed.accepted if v in holding and v not in settled)


def _kept_counts(seeds: np.ndarray, at: np.ndarray) -> dict[int, int]:
    """``{object: its cut voxels this grow keeps cut}`` of the locked voxels ``at``."""
    codes = seeds.reshape(-1)[at].astype(np.int64)
    codes = codes[cuts.is_cut(codes)]
    if not codes.size:
        return {}
    objs, n = np.unique(cuts.cut_object(codes), return_counts=True)
    return {int(v): int(k) for v, k in zip(objs, n)}


def regrown_note(state: ViewerState, values, kept_cuts=None, kept_added=None, *,
                 barred: bool = False) -> str:
    """What the preview line adds when accepted objects are re-grown: a re-grow starts from
    their seeds, while the voxels cut from them since their Accept (``kept_cuts``: object →
    voxels) stay cut — ``barred``: from that object only, others may grow into them; else
    locked for all — and those added to them since (``kept_added``) stay theirs — Discard
    leaves them as they were ('' when none)."""
    if not values:
        return ""
    kept_cuts, kept_added = kept_cuts or {}, kept_added or {}
    name = {v: lut_row(state, v).name for v in values}
    one = len(values) == 1
    its = "its" if one else "their"
    cut = [f"{count(kept_cuts[v], 'voxel')} cut from {name[v]}" for v in values if kept_cuts.get(v)]
    add = [f"{count(kept_added[v], 'voxel')} added to {name[v]}" for v in values
           if kept_added.get(v)]
    said = ""
    if cut:     # "its": the one object cut
        who = "it does not grow back into them, other objects may" if len(cut) == 1 and barred \
            else ("none grows back into its own, other objects may" if barred
                  else "no object grows into them")
        said += (f"{', '.join(cut)} since {'its' if len(cut) == 1 else 'their'} Accept stay cut "
                 f"({who}); ")
    if add:
        who = [v for v in values if kept_added.get(v)]
        said += (f"{', '.join(add)} since {'its' if len(add) == 1 else 'their'} Accept stay "
                 f"{name[who[0]] if len(add) == 1 else 'theirs'}; ")
    if not said:
        said = f"edits made on {'it' if one else 'them'} since {its} Accept are kept; "
    return (f" — re-grows {', '.join(name[v] for v in values)} from {its} seeds (seeds "
            f"changed, or other seeds lie on {its} voxels): {said}Discard leaves "
            f"{'it as it was' if one else 'them as they were'}")


def _alone(seeds: np.ndarray, background) -> int | None:
    """The one object value among the seeds (accepted objects' included) when nothing else is
    seeded — no background seeds, no other object's — else None.  Such a grow has no rival:
    its front takes every free voxel of the volume."""
    if background is not None:
        return None
    kinds = np.unique(seeds[seeds != 0])             # seeds are sparse: only they are read
    return int(kinds[0]) if kinds.size == 1 else None


def alone_warning(state: ViewerState) -> str:
    """What the panel says under a preview grown from one object's seeds alone ('' if not)."""
    ed = state.editor
    value = None if ed is None or ed.preview is None else ed.preview.alone
    if value is None:
        return ""
    return (f"{lut_row(state, value).name} took every free voxel: nothing was seeded against "
            "it. Paint Background seeds around it (seeds for: Background)")


def needs_exact_follow_up(state: ViewerState) -> bool:
    """A live re-grow continued the grower's front and no stroke came since: the exact grow
    must replace it, so that what stays on show is voxel for voxel what Grow gives."""
    ed = state.editor
    job = None if ed is None else ed.job
    return bool(job is not None and job.done and job.taken and not job.exact and job.incremental
                and ed.preview is not None and ed.stroke is None
                and job.seeds_revision == ed.seeds_revision)


def poll(state: ViewerState) -> bool:
    """Every frame: show a finished grow as the preview (True when it did).  A preview whose
    labels were replaced behind its back (undo, a file opened) is dropped."""
    ed = state.editor
    if ed is None:
        return False
    if ed.preview is not None and state.labels is not ed.preview.labels:
        _put_back(ed.preview)     # the replaced labels may come back through undo/redo
        ed.preview = None
        state.status = "grow preview dropped (the labels changed)"
    job = ed.job
    if job is None or not job.done or job.taken:
        return False
    job.taken = True
    if job.error:
        state.error = job.error
        ed.accept_pending = False
        return False
    if job.stopped or job.result is None:
        state.status = "grow cancelled"
        ed.accept_pending = False
        return False
    _show(state, np.asarray(job.result))
    if ed.preview is not None:
        ed.preview.alone = job.alone
        if job.alone is not None:
            state.status = f"grow preview: {alone_warning(state)}"
        state.status += regrown_note(state, job.regrown, job.kept_cuts, job.kept_added,
                                     barred=job.cuts_barred)
    return True


def _show(state: ViewerState, result: np.ndarray) -> None:
    ed = editor(state)
    vol = state.volume
    if result.shape != tuple(vol.data.shape[:3]):
        state.error = f"grow returned shape {result.shape}, the volume is {vol.data.shape[:3]}"
        return
    lab = ensure_labels(state)
    if ed.preview is None:
        original = LabelVolume(ids=lab.ids.copy(), values=lab.values.copy(), affine=lab.affine,
                               spacing=lab.spacing, path=lab.path, metadata=dict(lab.metadata))
        ed.preview = GrowPreview(original, state.lut.copy(), lab)
    present = _present_values(result)
    slots = label_table.unused(lab)
    table = np.union1d(lab.values, present)
    rewrite = label_table.set_values(lab, table)            # new values between old ones move IDs
    label_table.set_unused(lab, slots - set(present.tolist()))
    box = _write_changed(lab.ids, _compact(result, lab.values, lab.ids.dtype))
    missing = [int(v) for v in present[1:] if int(v) not in state.lut.entries]
    for v in missing:        # one at a time: each new colour is told from the one before
        state.lut.entries[v] = lut_row(state, v)
    state.lut.revision += 1
    if rewrite or box is not None:
        state.labels_changed(None if rewrite else box)
    state.status = f"grow preview: {count(len(present) - 1, 'object')}: Accept or Discard"


def _present_values(result: np.ndarray) -> np.ndarray:
    """The sorted values in a grow result, 0 first (a bincount when they are small and
    non-negative: ~10× faster than np.unique's sort at 256³)."""
    lo, hi = int(result.min(initial=0)), int(result.max(initial=0))
    if lo >= 0 and hi < 1 << 22:
        found = np.flatnonzero(np.bincount(result.ravel(), minlength=1))
    else:
        found = np.unique(result)
    return np.union1d([0], found).astype(np.int64)


def _compact(result: np.ndarray, values: np.ndarray, dtype) -> np.ndarray:
    """``result`` (file values, all in ``values``) in the compact IDs of ``values``."""
    hi = int(values[-1])
    if int(values[0]) >= 0 and hi < 1 << 22 and result.min(initial=0) >= 0:
        table = np.zeros(hi + 1, dtype)
        table[values] = np.arange(len(values), dtype=dtype)
        return table[result]
    return np.searchsorted(values, result).astype(dtype)


def _write_changed(ids: np.ndarray, new: np.ndarray):
    """Write ``new`` into ``ids`` where they differ; returns the box written (None: no change)."""
    box = bbox(ids != new)
    if box is not None:
        ids[box] = new[box]
    return box


def preview_is_current(state: ViewerState) -> bool:
    """Whether the preview on show is the grow of the seeds as they are now: no grow running
    and, with "update after each stroke", none due for a stroke since and no exact follow-up
    of a quick re-grow due."""
    ed = state.editor
    job = None if ed is None else ed.job
    if job is None:
        return True
    if job.running or not job.taken:
        return False
    if not ed.live:
        return True
    # the seeds effect re-grows after a stroke only while there are seeds (see SeedsEffect.poll)
    regrow_due = (job.seeds_revision != ed.seeds_revision and ed.seeds is not None
                  and bool(ed.seeds.any()))
    return not (regrow_due or needs_exact_follow_up(state))


def accept(state: ViewerState) -> bool:
    """Keep the preview: one undo step (a region step over the box where the preview differs
    from the labels before it); the seeds stay.  Nothing is uploaded: the views already show
    it.  While the grow of the last strokes is still to come (a correction dab re-growing, the
    exact grow after a quick one) Accept waits for it — ``accept_pending``, done by the seeds
    effect's poll — so what is kept is what Grow gives for these seeds, the last dab in it."""
    ed = state.editor
    if ed is None or ed.preview is None:
        return False
    if not preview_is_current(state):
        ed.accept_pending = True
        state.status = "Accept waits for the grow of the last strokes..."
        return False
    ed.accept_pending = False
    p = ed.preview
    ed.preview = None
    lab, orig = p.labels, p.original
    same_table = np.array_equal(orig.values, lab.values)
    then = orig.ids if same_table else label_table.recompact(orig.ids, orig.values, lab.values)
    box = _changed_box(lab.ids, then)
    rows = _changed_rows(p.original_lut, state.lut)
    lut_before = {v: _row_copy(p.original_lut, v) for v in rows}
    lut_after = {v: _row_copy(state.lut, v) for v in rows}
    edit = Edit("region", "grow from seeds",
                RegionSide("labels", box, orig.ids[box].copy(), orig.values.copy(),
                           lut_before, label_table.unused(orig)),
                RegionSide("labels", box, lab.ids[box].copy(), lab.values.copy(),
                           lut_after, label_table.unused(lab)))
    done_before = {id(e) for e in state.history.undo_stack}
    state.history.push(edit)
    if ed.seeds is not None:       # these objects are now as accepted (until undone or re-seeded)
        # an object this grow kept (settled, not re-grown) keeps the mark it had: undoing this
        # Accept must not unsettle it, or the next Grow re-grew it from its seeds silently
        settled = set(ed.job.settled) if ed.job is not None else set()
        for v in _object_seed_values(ed.seeds):
            old = ed.accepted.get(v)
            kept = (old is not None and (old is OPENED or id(old) in done_before)
                    and v in settled)
            if not kept:
                ed.accepted[v] = edit
    state.selection &= set(state.object_values())
    # the seeds stay, a layer of their own: background seeds keep walling in the next object's
    # grow, and correction strokes later re-grow the object they are for
    ed.regrow_values.clear()
    ed.seeds_revision += 1
    ed.seeds_in_3d = False
    state.status = "grow accepted (Ctrl+Z undoes); the seeds stay for the next object"
    return True


def _changed_box(ids: np.ndarray, other: np.ndarray) -> tuple:
    box = bbox(ids != other)
    return box if box is not None else tuple(slice(0, 0) for _ in ids.shape)


def _row_copy(lut: LookupTable, value: int):
    e = lut.entries.get(value)
    return None if e is None else replace(e)


def _changed_rows(before: LookupTable, after: LookupTable) -> list[int]:
    """LUT values whose row differs (added, removed or changed) between two tables."""
    keys = set(before.entries) | set(after.entries)
    return sorted(v for v in keys if before.entries.get(v) != after.entries.get(v))


def _put_back(p: GrowPreview):
    """Write the labels from before the preview back into ``p.labels`` (in place: the same
    object may sit in the undo history); returns (IDs renumbered, box written or None)."""
    lab, orig = p.labels, p.original
    rewrite = label_table.set_values(lab, orig.values)
    label_table.set_unused(lab, label_table.unused(orig))
    return rewrite, _write_changed(lab.ids, orig.ids.astype(lab.ids.dtype, copy=False))


def discard(state: ViewerState, *, quiet: bool = False) -> bool:
    """Drop the preview: the labels from before come back (the seeds stay, to edit and regrow)."""
    ed = state.editor
    if ed is None:
        return False
    ed.accept_pending = False
    if ed.job is not None and ed.job.running:
        ed.job.cancel()
    if ed.preview is None:
        return False
    p = ed.preview
    ed.preview = None
    if not quiet:
        ed.seeds_in_3d = False    # the seeds stay, shown in the slices; painting shows them again
    if state.labels is not p.labels:  # labels opened over the preview: they and their table stay
        _put_back(p)
        return True
    old_revision = state.lut.revision
    state.lut = p.original_lut.copy()
    state.lut.revision = max(state.lut.revision, old_revision) + 1  # the uploader sees a change
    rewrite, box = _put_back(p)
    if rewrite or box is not None:
        state.labels_changed(None if rewrite else box)
    state.selection &= set(state.object_values())
    if not quiet:
        state.status = "grow preview discarded"
    return True
