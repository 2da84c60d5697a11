"""``"adaptive-bgedge"``: ``"adaptive-walk"``, with background strokes starting at the relief
they are painted on.

Why (docs/grow.md, "Drops after a correction round, and background strokes that start at their
edge"): of the default's correction rounds that lower the mean Dice on the 37 seen cases, 28 of
43 are on one-object cases (lesions, the hippocampus), and in 17 of those a background
correction disc, painted on a false-positive component next to the object, floods the object's
own voxels beyond it: every seed starts its
paths at ridge 0 (its own relief is not counted), so the disc's voxels on the object's slope
enter the object below the ridges the object's front crossed to get there.  Those rounds are
not model refits — with one object the margins are 0 everywhere — but the flood.

The rule, where fewer than three objects are seeded (where ``"adaptive-walk"`` is
``"adaptive"``: no walk): a background stroke (26-connected background seed voxels) of at least
:data:`MIN_VOXELS` voxels starts every voxel at its own relief (:mod:`.seed_ridge`'s
``"voxel"`` rule), so it crosses the edge it lies on only by paying it, as a marker does in the
watershed.  Object strokes and single background voxels (dots) start at 0 as in
``"adaptive"``: charging the objects' 3×3 discs, which on small organs lie on edges, and the
benchmark's sparse background dots, which lie on texture crests, cost round 0 on the CT and the
lung lesion (docs/grow.md, "One background dab that shrinks the liver, measured").  Everything
else is ``"adaptive-walk"`` (:mod:`.grow_walk`): with three or more objects seeded it is that
method voxel for voxel (there the rule added drops on tuning-8: the walk re-decides the faces
anyway).  The start ridges are a function of the seeds alone, so a continued
front gives the continued flood, and after ``reset_front()`` a grow is what a fresh grower
gives for the same seeds.  Seeds are fixed: they never change label.

>>> import numpy as np
>>> relief = np.array([0.0, 3.0, 5.0, 1.0, 0.5], np.float32)
>>> seeds = np.array([9, 9, 0, 1, 9])             # a two-voxel background stroke, an object, a dot
>>> index = np.flatnonzero(seeds)
>>> background_start(relief, index, seeds[index], (1, 1, 5), 9).tolist()
[0.0, 3.0, 0.0, 0.0]
"""

from __future__ import annotations

import functools

import numpy as np

from . import grow_walk
from . import seed_ridge

# Chosen on tuning-8 only (the 37 seen cases; docs/grow.md "Drops after a correction round, and
# background strokes that start at their edge"): 2 keeps the benchmark's single-voxel background
# dots at ridge 0.
MIN_VOXELS = 2


def background_start(relief, index, values, grid, background):
    """float32 start ridge of the seed voxels ``index`` (flat, sorted) carrying ``values``:
    each voxel's own relief on background strokes of at least :data:`MIN_VOXELS` voxels, 0
    elsewhere (object seeds, background dots, no background value)."""
    start = np.zeros(index.size, np.float32)
    if background is None or index.size == 0:
        return start
    on_bg = np.flatnonzero(values == background)
    if on_bg.size == 0:
        return start
    strokes = seed_ridge.stroke_ids(index[on_bg], values[on_bg], grid)
    big = np.bincount(strokes)[strokes] >= MIN_VOXELS
    start[on_bg[big]] = np.asarray(relief[index[on_bg[big]]], np.float32)
    return start


@functools.lru_cache(maxsize=4)
def _grower_class(base_class):
    """``base_class`` (:class:`.grow.SeedGrower`, passed in: this module does not import
    :mod:`.grow`) with the adaptive front's start ridges set by :func:`background_start`."""

    class BackgroundEdgeGrower(base_class):
        background_value = None   # set by the body before every grow

        def _starts(self, seed_index, seed_vals):
            return background_start(self._ir[:, 1], seed_index, seed_vals, self._grid,
                                    self.background_value)

        def _start_ridge(self, n, seed_index, seed_vals):
            ridge = np.zeros(n, np.float32)
            ridge[seed_index] = self._starts(seed_index, seed_vals)
            return ridge

        def _can_continue(self, last, seed_index, seed_vals, vals, background, locked):
            # a dot that a new stroke joins now starts at its relief: a start that rises cannot
            # be continued (a front only lowers distances), so that grow is a full one
            if not super()._can_continue(last, seed_index, seed_vals, vals, background, locked):
                return False
            old = last["seed_index"]
            at = np.searchsorted(seed_index, old)
            return not np.any(self._starts(seed_index, seed_vals)[at] > last["ridge"][old])

        def _restart_seeds(self, ridge, seed_index, seed_vals, new):
            # a continued front: the new seeds start at their own ridges (old ones keep theirs:
            # _can_continue refused a grow in which one would rise)
            start = self._starts(seed_index, seed_vals)
            moved = seed_index[start != ridge[seed_index]]
            ridge[seed_index] = start
            return np.union1d(new, moved)

    return BackgroundEdgeGrower


class BackgroundEdgeGrow(grow_walk.WalkGrow):
    """The ``"adaptive-bgedge"`` grow body: :class:`.grow_walk.WalkGrow` on an adaptive grower
    whose background strokes start at their relief."""

    def __init__(self, grower_class, image, *, spacing=None, mask=None, options=None):
        super().__init__(_grower_class(grower_class), image, spacing=spacing, mask=mask,
                         options=options)

    def grow(self, seeds, values, existing, *, background=None, **kwargs):
        """As :meth:`.grow_walk.WalkGrow.grow`, the background value handed to the front where
        fewer than :data:`.grow_walk.MIN_OBJECTS` objects are seeded (no walk; with the walk the
        rule is off: ``"adaptive-walk"`` voxel for voxel)."""
        # off where the walk runs (>= grow_walk.MIN_OBJECTS objects): there the rule moved the
        # drops 14 -> 22 on tuning-8 while the one-object cases' fell 28 -> 25 (T fails: 48 vs
        # 43; docs/runs/candb_t8_everywhere.json)
        charged = not grow_walk.walks(values, background)
        self.base.background_value = background if charged else None
        return super().grow(seeds, values, existing, background=background, **kwargs)


def body_for(grower, image, *, spacing, mask, options):
    """The ``"adaptive-bgedge"`` body of ``grower`` (a :class:`.grow.SeedGrower`)."""
    return BackgroundEdgeGrow(type(grower), image, spacing=spacing, mask=mask, options=options)
