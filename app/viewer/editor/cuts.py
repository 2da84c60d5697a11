"""Cuts that stay cut: voxels an edit took from an accepted object are never given back to it by
a later Grow, unless the user seeds them for it again.

A Grow re-grows an accepted object from its seeds when its seeds changed or other seeds lie on
its voxels (:mod:`tagcast.viewer.editor.grow_preview`); without a record of the cuts made since
its Accept, that re-grow flooded them again — an erased leak, a vessel cut off with Scissors, the
shell Margin took.  The record lives in the seed layer itself, as a *cut marker* on each such
voxel that holds no seed: ``cut_marker(v)`` = ``BACKGROUND_SEED - v`` (below every seed value:
objects are 1 or more, background seeds -1), so it follows every edit's undo step, the
autosave, the saved ``.seg.nrrd`` and scene, as the seeds do.

The rules (:func:`~tagcast.viewer.editor.seed_follow.follow_voxels` applies them on every edit
of voxels; :func:`locked_cuts` at every Grow):

* a voxel an edit takes from an accepted object V (erase, Scissors, Margin, Smoothing, Hollow,
  Threshold, Logical, Islands, paint of another object) and that holds no seed after the edit
  is marked "cut from V";
* painting V back onto it (an edit) or painting a seed on it (for V, another object or the
  background: the seed is the user's newer word) removes the marker; erasing seeds does not;
* a Grow that re-grows V keeps V's cut voxels as they are (no object grows into them: they are
  locked, as kept labels are); a Grow that keeps V as accepted leaves them free, for the new
  object and the background to compete for (V does not grow then);
* deleting V drops its markers, merging V into K makes them K's.

A voxel holds one marker: cut from V, then painted W and cut from W, it is W's cut only.
"""

from __future__ import annotations

import numpy as np

from tagcast.viewer.editor.state import BACKGROUND_SEED


def cut_marker(value):
    """The seed-layer value that marks a voxel cut from object ``value`` (scalar or array)."""
    return BACKGROUND_SEED - value


def cut_object(marker):
    """The object a cut marker (or array of them) was cut from."""
    return BACKGROUND_SEED - marker


def is_cut(seeds) -> np.ndarray | bool:
    """Where seed-layer values are cut markers (not seeds)."""
    return np.asarray(seeds) < BACKGROUND_SEED


def is_seed(seeds) -> np.ndarray | bool:
    """Where seed-layer values are seeds (an object's or the background's), not markers."""
    s = np.asarray(seeds)
    return (s != 0) & (s >= BACKGROUND_SEED)


def seed_count(seeds) -> int:
    """The seed voxels of a seed layer (cut markers are not seeds)."""
    if seeds is None:
        return 0
    return int(np.count_nonzero(seeds)) - int(np.count_nonzero(np.asarray(seeds) < BACKGROUND_SEED))


def cut_counts(seeds) -> dict[int, int]:
    """``{object value: voxels marked cut from it}`` of a seed layer (the markers are sparse)."""
    if seeds is None:
        return {}
    flat = np.asarray(seeds).ravel()
    at = np.flatnonzero(flat < BACKGROUND_SEED)
    if not at.size:
        return {}
    objs, counts = np.unique(cut_object(flat[at].astype(np.int64)), return_counts=True)
    return {int(v): int(n) for v, n in zip(objs, counts)}


def without_cuts(seeds: np.ndarray) -> np.ndarray:
    """``seeds`` with the cut markers as 0 (a copy when it has any; the seeds to grow)."""
    cut = seeds < BACKGROUND_SEED
    if not cut.any():
        return seeds
    return np.where(cut, 0, seeds).astype(seeds.dtype)


def locked_cuts(seeds: np.ndarray, growing) -> np.ndarray:
    """Flat indices of the voxels cut from the objects in ``growing`` (the objects a Grow
    re-grows): kept as they are by that Grow."""
    flat = seeds.ravel()
    at = np.flatnonzero(flat < BACKGROUND_SEED)
    if not at.size or not len(growing):
        return at[:0]
    objs = cut_object(flat[at].astype(np.int64))
    return at[np.isin(objs, np.asarray(list(growing), np.int64))]


def to_mark(was: np.ndarray, now: np.ndarray, seeds_at: np.ndarray, accepted) -> np.ndarray:
    """Where an edit's changed voxels (object values ``was`` → ``now``, the seed layer
    ``seeds_at`` there once the seeds followed the voxels) get a "cut from ``was``" marker: an
    accepted object lost the voxel and no seed lies on it (an older marker is replaced: the
    newest cut is the one kept)."""
    if not len(accepted):
        return np.zeros(was.shape, bool)
    free = (seeds_at == 0) | (seeds_at < BACKGROUND_SEED)
    return ((was != now) & (was != 0) & free
            & np.isin(was, np.asarray(sorted(int(v) for v in accepted), np.int64)))
