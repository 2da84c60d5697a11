"""Corrections that always take: voxels an edit took from an accepted object are never given
back to it by a later Grow, and voxels an edit added to it stay it — unless the user seeds them
otherwise.

A Grow re-grows an accepted object from its seeds when its seeds changed or other seeds lie on
its voxels (:mod:`tagcast.viewer.editor.grow_preview`); without a record of the edits made since
its Accept, that re-grow flooded the cuts again — an erased leak, a vessel cut off with
Scissors, the shell Margin took — and dropped the additions — a missed lobe painted in, what
Threshold or Margin grow added.  The record lives in the seed layer itself, one *marker* on
each such voxel that holds no seed (:mod:`tagcast.io.seed_codes`: "cut from V" ``-2V``, "kept
for V" ``-2V - 1``, below every seed value), so it follows every edit's undo step, the
autosave, the saved ``.seg.nrrd`` and scene, as the seeds do.

The rules (:func:`~tagcast.viewer.editor.seed_follow.follow_voxels` applies them on every edit
of voxels; :func:`locked_cuts` and :func:`kept_voxels` at every Grow):

* a voxel an edit gives to an accepted object V (paint, Threshold, Margin, Logical, Fill
  between, Smoothing, Islands…) and that holds no seed after the edit is marked "kept for V";
* a voxel an edit takes from an accepted object V (erase, Scissors, Margin, Smoothing, Hollow,
  Threshold, Logical, Islands, paint of another object that is not accepted) and that holds no
  seed after the edit is marked "cut from V" (taken by another accepted object W, it is "kept
  for W", which keeps V out as well);
* painting a seed on a marked voxel (for V, another object or the background: the seed is the
  user's newer word) removes the marker; erasing seeds and Clear seeds do not;
* a Grow that re-grows V never gives V its cut voxels back: they are *barred for V alone*
  (:func:`barrier_of`, the grower's ``barrier``: V's front neither takes them nor passes
  through them), while a new object, a neighbour or the background may take them — with a
  grow method that cannot honour a barrier (``auto``, ``vote``…) they are locked for every
  object instead (:func:`locked_cuts`), as kept labels are; a Grow that keeps V as accepted
  leaves them free, for the new object and the background to compete for;
* every Grow keeps V's added voxels V — locked too (no object grows into them, nor does V
  grow from them: painting is "these voxels are V", seeds are "grow V from here"), also with
  *grow over other objects*;
* deleting V drops its markers, merging V into K makes them K's.

A voxel holds one marker: the newest edit's.
"""

from __future__ import annotations

import numpy as np
from tagcast.io.seed_codes import (  # noqa: F401 (the editor's names for the codes)
    cut_marker,
    is_cut,
    is_kept,
    is_marker,
    is_seed,
    kept_marker,
    marker_object,
)
from tagcast.viewer.editor.state import BACKGROUND_SEED

#: the object a cut marker (or array of them) was cut from
cut_object = marker_object


def seed_count(seeds) -> int:
    """The seed voxels of a seed layer (markers are not seeds)."""
    if seeds is None:
        return 0
    return int(np.count_nonzero(seeds)) - int(np.count_nonzero(np.asarray(seeds) < BACKGROUND_SEED))


def _marker_counts(seeds, kept: bool) -> dict[int, int]:
    if seeds is None:
        return {}
    flat = np.asarray(seeds).ravel()
    at = np.flatnonzero(flat < BACKGROUND_SEED)           # the markers are sparse
    codes = flat[at].astype(np.int64)
    codes = codes[(codes % 2 != 0) == kept]
    if not codes.size:
        return {}
    objs, counts = np.unique(marker_object(codes), return_counts=True)
    return {int(v): int(n) for v, n in zip(objs, counts)}


def cut_counts(seeds) -> dict[int, int]:
    """``{object value: voxels marked cut from it}`` of a seed layer."""
    return _marker_counts(seeds, kept=False)


def kept_counts(seeds) -> dict[int, int]:
    """``{object value: voxels marked added to it since its Accept}`` of a seed layer."""
    return _marker_counts(seeds, kept=True)


def without_markers(seeds: np.ndarray) -> np.ndarray:
    """``seeds`` with the markers as 0 (a copy when it has any; the seeds to grow)."""
    marked = seeds < BACKGROUND_SEED
    if not marked.any():
        return seeds
    return np.where(marked, 0, seeds).astype(seeds.dtype)


def locked_cuts(seeds: np.ndarray, growing) -> np.ndarray:
    """Flat indices of the voxels cut from the objects in ``growing`` (the objects a Grow
    re-grows): kept as they are by that Grow."""
    at, objs, kept = _markers(seeds)
    if not len(growing):
        return at[:0]
    return at[~kept & np.isin(objs, np.asarray(list(growing), np.int64))]


def barrier_of(seeds: np.ndarray, growing, dtype=None) -> np.ndarray | None:
    """The grower's ``barrier`` for a Grow that re-grows the objects ``growing``: per voxel
    the object it was cut from where that object is re-grown (0 elsewhere), in ``dtype``
    (the seeds'); None when no such cut exists."""
    at = locked_cuts(seeds, growing)
    if not at.size:
        return None
    out = np.zeros(seeds.shape, dtype or seeds.dtype)
    out.reshape(-1)[at] = marker_object(seeds.reshape(-1)[at].astype(np.int64))
    return out


def barred_counts(barrier: np.ndarray) -> dict[int, int]:
    """``{object: its voxels the barrier bars}`` of a :func:`barrier_of` result."""
    at = np.flatnonzero(barrier)
    objs, n = np.unique(barrier.reshape(-1)[at], return_counts=True)
    return {int(v): int(k) for v, k in zip(objs, n)}


def kept_voxels(seeds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(flat indices, objects) of the voxels added to accepted objects since their Accept."""
    at, objs, kept = _markers(seeds)
    return at[kept], objs[kept]


def _markers(seeds: np.ndarray):
    """(flat indices, objects, is-kept) of a seed layer's markers."""
    flat = seeds.ravel()
    at = np.flatnonzero(flat < BACKGROUND_SEED)
    codes = flat[at].astype(np.int64)
    return at, marker_object(codes), codes % 2 != 0


def markers_for(was: np.ndarray, now: np.ndarray, seeds_at: np.ndarray, accepted) -> np.ndarray:
    """The marker each of an edit's changed voxels gets (0: none), the edit having changed it
    from object ``was`` to ``now`` (values) with ``seeds_at`` on it once the seeds followed the
    voxels: "kept for ``now``" where an accepted object took it, else "cut from ``was``" where
    an accepted object lost it — on voxels that hold no seed (an older marker is replaced: the
    newest edit is the one kept)."""
    out = np.zeros(was.shape, np.int64)
    if not len(accepted):
        return out
    free = (seeds_at == 0) | (seeds_at < BACKGROUND_SEED)
    acc = np.asarray(sorted(int(v) for v in accepted), np.int64)
    moved = (was != now) & free
    gained = moved & (now != 0) & np.isin(now, acc)
    lost = moved & (was != 0) & np.isin(was, acc) & ~gained
    out[gained] = kept_marker(now[gained].astype(np.int64))
    out[lost] = cut_marker(was[lost].astype(np.int64))
    return out
