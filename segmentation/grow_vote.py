"""A consensus of differently built grows: the voxel-wise majority of three tagcast methods.

No single method wins everywhere (docs/grow.md): ``"adaptive"`` (minimax relief flood with
per-object models) leaks on some CT vertebrae and lesions, where the marker watershed on the
Sobel gradient (``"sobel-watershed"``) holds, and FastGrowCut's plain |ΔI| path (``"growcut"``)
wins on chest CT — and they fail on different voxels.  The vote grows the same seeds with all
three (:data:`MEMBERS`, each through its own :class:`.grow.SeedGrower`, so each keeps its own
features and incremental front) and takes, per voxel:

1. the majority: ``adaptive``'s label, except where the other two agree with each other and
   not with it (three different labels → ``adaptive``'s);
2. with ``islands=True``, every 26-connected region of one value of that map which holds a
   voxel the majority took from ``adaptive`` and no seed voxel of its own value (background
   seeds count for 0) goes back to ``adaptive``'s labels — a majority must not leave pieces
   cut off from every seed of the object it names;
3. with ``coarse_above=N``, on volumes of more than N voxels the two other members grow on a
   grid coarsened by a whole factor per axis (block means, as :mod:`.grow_auto`'s folds do),
   their labels read back by nearest voxel, so that the vote costs little more than
   ``adaptive`` alone on big volumes.

Seeds keep their value (they do in every member); voxels walled off by the mask or kept
``labels`` are the same in every member and are never voted over.  The vote is a function of
the members' outputs, so after ``reset_front()`` it is what a fresh grower gives, voxel for
voxel.  The rule and its measurements: docs/grow.md "A consensus of differently-built grows".
"""

from __future__ import annotations

import numpy as np

from .errors import SegmentationError
# the coarse grid of auto's folds: the same whole factors, block means and first voxels
from .grow_auto import _coarse_factor, _coarse_nearest, _coarse_seeds, coarse_grid
from .grow_features import as_grid

BASE = "adaptive"                            # the member whose label stands unless outvoted
HELPERS = ("sobel-watershed", "growcut")     # the two that can outvote it together
MEMBERS = (BASE,) + HELPERS
COARSE_ABOVE = 1 << 20   # voxels: above, the helpers grow on a coarser grid (the 256³ time target)


def majority(base, first, second):
    """(votes, taken): ``base`` except where ``first == second != base`` (there ``first``);
    ``taken`` marks those voxels.  Arrays of one shape."""
    taken = (first == second) & (first != base)
    out = base.copy()
    out[taken] = first[taken]
    return out, taken


def return_islands(votes, base, taken, seeds, background):
    """``votes`` with every 26-connected region of one value that holds a ``taken`` voxel and
    no seed voxel of its own value (``seeds`` in seed values; ``background`` counts as 0) set
    back to ``base``'s labels.  3D arrays; returns a new array."""
    from skimage.measure import label as regions

    out = votes.copy()
    if not taken.any():
        return out
    comps = regions(votes.astype(np.int64), background=-1, connectivity=3)
    at = seeds != 0
    own = seeds[at].astype(np.int64)
    if background is not None:
        own[own == background] = 0
    seeded = np.unique(comps[at][votes[at].astype(np.int64) == own])
    orphans = np.setdiff1d(np.unique(comps[taken]), seeded)
    if orphans.size:
        back = np.isin(comps, orphans)
        out[back] = base[back]
    return out


class VoteGrow:
    """The ``"vote"`` grow body: three member growers on one image, their labels voted.

    ``grower_class`` is :class:`.grow.SeedGrower` (passed in: this module does not import
    :mod:`.grow`); ``options`` are the grow options (``connectivity``, ``relief_sigma``: for
    ``adaptive`` only)."""

    def __init__(self, grower_class, image, *, spacing=None, mask=None, options=None,
                 islands=True, coarse_above=None):
        opts = {k: v for k, v in (options or {}).items() if v is not None}
        self.islands = bool(islands)
        self.base = grower_class(image, spacing=spacing, mask=mask, method=BASE, **opts)
        grid = self.base._grid
        self.factor = (1, 1, 1)
        if coarse_above is not None and int(np.prod(grid)) > coarse_above:
            self.factor = _coarse_factor(grid, coarse_above)
        self._grid = grid
        self._mask = self.base.mask          # on the 3D grid, or None
        if any(k > 1 for k in self.factor):
            small, sp, cmask = coarse_grid(image, self.base.spacing, self._mask, self.factor)
            self.helpers = {m: grower_class(small, spacing=sp, mask=cmask, method=m)
                            for m in HELPERS}
        else:
            self.helpers = {m: grower_class(image, spacing=spacing, mask=mask, method=m)
                            for m in HELPERS}

    @property
    def last_was_incremental(self):
        """Whether the last grow continued ``adaptive``'s previous front."""
        return self.base.last_was_incremental

    def reset_front(self):
        self.base.reset_front()
        for g in self.helpers.values():
            g.reset_front()

    def _helper_labels(self, seeds, *, background, labels, overwrite, cancel, model_only):
        """Each helper's labels on the full 3D grid (grown coarse and read back when coarse)."""
        kw = {"overwrite": overwrite, "cancel": cancel, "model_only": model_only}
        if self.factor == (1, 1, 1):
            return [as_grid(g.grow(seeds, background=background, labels=labels, **kw))
                    for g in self.helpers.values()]
        f = self.factor
        small = _coarse_seeds(as_grid(np.asarray(seeds)), f)
        small_labels = None if labels is None else _coarse_nearest(as_grid(np.asarray(labels)), f)
        out = []
        for g in self.helpers.values():   # (a background that vanished: SegmentationError)
            lab = g.grow(small, background=background, labels=small_labels, **kw)
            for axis, k in enumerate(f):
                lab = np.repeat(lab, k, axis=axis)
            out.append(lab[tuple(slice(0, n) for n in self._grid)])
        return out

    def _locked(self, existing, growing, overwrite):
        locked = np.zeros(self._grid, bool) if self._mask is None else ~self._mask
        if existing is not None and not overwrite:
            locked |= (existing != 0) & ~np.isin(existing, growing)
        return locked

    def grow(self, seeds, values, existing, *, background=None, labels=None, overwrite=False,
             progress=None, cancel=None, model_only=()):
        """The vote of the members' grows of ``seeds`` (``values`` and ``existing`` as
        :meth:`.grow.SeedGrower.grow` checked them; the other arguments are its own)."""
        part = (lambda lo, hi: (lambda f: progress(lo + (hi - lo) * f))) if progress \
            else (lambda lo, hi: None)
        base = self.base.grow(seeds, background=background, labels=labels, overwrite=overwrite,
                              progress=part(0.0, 0.6), cancel=cancel, model_only=model_only)
        try:
            first, second = self._helper_labels(seeds, background=background, labels=labels,
                                                overwrite=overwrite, cancel=cancel,
                                                model_only=model_only)
        except SegmentationError:
            # a helper cannot grow these seeds (only on the coarse grid, where seeds of one
            # value may vanish into a neighbour's block): no vote, adaptive's labels
            return base
        grid_base = as_grid(base)
        votes, taken = majority(grid_base, first.astype(base.dtype, copy=False),
                                second.astype(base.dtype, copy=False))
        held = {int(v) for v in model_only}
        growing = [v for v in values if v not in held]
        locked = self._locked(existing, growing, overwrite)
        if locked.any():
            votes[locked & taken] = grid_base[locked & taken]
            taken &= ~locked
        if self.islands:
            votes = return_islands(votes, grid_base, taken, as_grid(np.asarray(seeds)),
                                   background)
        if progress is not None:
            progress(1.0)
        return votes.reshape(base.shape)


def body_for(grower, image, *, spacing, mask, options):
    """The ``"vote"`` body of ``grower`` (a :class:`.grow.SeedGrower`): the rule chosen on
    tuning-3 (``vote-c`` of the benchmark: islands given back, helpers coarse above
    :data:`COARSE_ABOVE` voxels)."""
    return VoteGrow(type(grower), image, spacing=spacing, mask=mask, options=options,
                    islands=True, coarse_above=COARSE_ABOVE)
