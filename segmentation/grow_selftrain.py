"""``"adaptive-selftrain"``: the ``"adaptive"`` grow, its pair weights checked on a first pass.

Why (docs/grow.md, "Why adaptive starts low on the CHO nuclei" and "Pair weights learnt from a
first pass"): ``"adaptive"`` weighs each pair of objects' models by how well they tell the
pair's own held-out *seeds* apart (:func:`.grow_models.pair_reliability`).  The seeds are three
small discs at each object's bright core, so two nuclei of different brightness look perfectly
separable — yet the dim one's model explains the bright one's darker inner parts better than
the bright one's own, the bright one pays a margin there, the background (no model, no margin)
takes them: 97–99 % of the default's round-0 errors on the CHO nuclei are object voxels given to
the background.  The seeds cannot show that; the object's region can.

So a full grow is run twice: the first is the ``"adaptive"`` grow; then each pair's
reliability is measured again on the *interior* of the objects' first-pass regions (voxels
whose six neighbours carry the same label, seeds left out; at most :data:`SAMPLES` per object,
every n-th in voxel order), each voxel scored by the models fitted on all seeds (as
:func:`.grow_models.margin_tables` fits them), with the seeds' balanced-accuracy rescaling
(:data:`.grow_models.PAIR_FULL`).  Where that is at least :data:`TRUST_DROP` below the weight
the seeds gave, the pair's weight becomes it (a first pass can only take trust away, never give
a pair more than its seeds showed, and small gaps are left alone — the guards against drift).
Where no pair's weight falls, or fewer than two objects are seeded (no model weighs anything
then), the first grow is the answer: ``"adaptive"`` voxel for voxel.  Otherwise the second grow,
with the lowered weights, is.

Above :data:`COARSE_ABOVE` voxels the first pass grows on a coarser grid (block means; the
256³ time target), and its bounds go into the one grow of the full grid.

Every grow is a function of the seeds alone: a re-grow that continues the last front (strokes
only added, models as fitted) does so with the last second pass's costs, as ``"adaptive"``
does; a full re-grow runs both passes again.  After ``reset_front()`` a grow is what a fresh
grower gives.
"""

from __future__ import annotations

import numpy as np

from . import grow_models as gm
from .errors import SegmentationError
from .grow_delegate import DelegatingGrow
from .grow_auto import _coarse_factor, _coarse_nearest, _coarse_seeds, coarse_grid
from .grow_features import as_grid

BASE = "adaptive"
SAMPLES = 3000   # region voxels per object scored (every n-th of its interior, in voxel order)
# A pair's weight is lowered only where its regions show it at least TRUST_DROP below what its
# seeds showed: smaller gaps are the noise of a first pass whose regions move with every
# correction, and lowering on them added correction rounds that lower the Dice (chosen on
# tuning-4: 0 / 0.1 / 0.2 / 0.3 gave 22 / 22 / 19 / 21 such rounds, the default 19;
# docs/grow.md "Pair weights learnt from a first pass").
TRUST_DROP = 0.2
# Above this many voxels the first pass grows on a grid coarsened by a whole factor per axis
# (block means, seeds and labels as grow_auto's folds take them): two full-resolution fronts
# took 2.26x the watershed's CPU at 256³ (the target is at most 2x); the coarse pass is always a
# full grow (a function of the seeds), run before every grow of the full grid.
COARSE_ABOVE = 1 << 20


def interior(label_grid):
    """Voxels whose six face neighbours (inside the volume) carry the same label, and whose
    label is set (≥ 0): the first pass's confident core, away from every boundary it drew."""
    lab = np.asarray(label_grid)
    inner = lab >= 0
    for axis in range(lab.ndim):
        if lab.shape[axis] < 2:
            continue
        lo = [slice(None)] * lab.ndim
        hi = [slice(None)] * lab.ndim
        lo[axis], hi[axis] = slice(0, -1), slice(1, None)
        same = lab[tuple(lo)] == lab[tuple(hi)]
        inner[tuple(lo)] &= same
        inner[tuple(hi)] &= same
    return inner


def region_samples(label, grid, seed_index, free, n_labels, per_object=None):
    """Voxel indices (flat) and their labels: up to ``per_object`` interior voxels of each
    object's region (``label`` flat, -1 unlabelled), seeds and ``free`` labels left out."""
    per_object = SAMPLES if per_object is None else per_object
    core = interior(np.asarray(label).reshape(grid)).ravel()
    core[np.asarray(seed_index, np.int64)] = False
    is_free = np.zeros(n_labels, bool)
    is_free[list(free)] = True
    core &= ~is_free[np.maximum(label, 0)]
    idx = np.flatnonzero(core)
    lab = label[idx]
    order = np.argsort(lab, kind="stable")      # grouped by label, voxel order within
    idx, lab = idx[order], lab[order]
    starts = np.flatnonzero(np.r_[True, lab[1:] != lab[:-1]]) if lab.size else np.zeros(0, int)
    counts = np.diff(np.r_[starts, lab.size])
    step = np.maximum(1, counts // per_object)
    rank = np.arange(lab.size) - np.repeat(starts, counts)
    keep = rank % np.repeat(step, counts) == 0
    return idx[keep], lab[keep]


def _nll(bins_at_seeds, seed_label, n_labels, centres, noise, seed_weight):
    """``(F, K, B)``: each label's negative log-likelihood per feature bin, the models of
    :func:`.grow_models.margin_tables` (smoothed seed histograms with the uniform floor)."""
    n_feat, n_bins = centres.shape
    out = np.empty((n_feat, n_labels, n_bins))
    for f in range(n_feat):
        hist = gm._histograms(bins_at_seeds, seed_label, n_labels, centres, noise, seed_weight, f)
        hist /= np.maximum(hist.sum(axis=1, keepdims=True), 1e-12)
        out[f] = -np.log((1.0 - gm._FLOOR) * hist + gm._FLOOR / n_bins)
    return out


def region_reliability(nll, bins, sample_index, sample_label, n_labels, *, free=(),
                       weights=None, full=None):
    """``(K, K)``: how well each pair's models tell the pair's *region* voxels apart — as
    :func:`.grow_models.pair_reliability` does for held-out seeds: per pair the balanced
    accuracy of the two-way choice (naive Bayes over the features, ties half), rescaled so
    chance is 0 and ``full`` of the way to all right is 1.  Pairs with a free label or a label
    without samples get 1."""
    full = gm.PAIR_FULL if full is None else full
    weights = (gm.MODEL_WEIGHT, gm.TEXTURE_WEIGHT) if weights is None else weights
    right = np.zeros((n_labels, n_labels))
    total = np.bincount(sample_label, minlength=n_labels).astype(float)
    for lab in np.flatnonzero(total):
        at = sample_index[sample_label == lab]
        score = np.zeros((at.size, n_labels))
        for f in range(nll.shape[0]):
            score += weights[f] * nll[f][:, bins[f, at]].T
        own = score[:, lab][:, None]
        right[lab] = (own < score).sum(axis=0) + 0.5 * (own == score).sum(axis=0)
    acc = right / np.maximum(total[:, None], 1e-12)
    seen = total > 0
    pair = np.where(seen[:, None] & seen[None, :], 0.5 * (acc + acc.T), 1.0)
    rel = np.clip((2.0 * pair - 1.0) / max(full, 1e-12), 0.0, 1.0)
    out = np.ones((n_labels, n_labels))
    objects = [k for k in range(n_labels) if k not in set(free)]
    sub = np.ix_(objects, objects)
    out[sub] = rel[sub]
    return out


def first_pass_limit(grower, run):
    """The pair weights' upper bounds a first pass ``run`` (a :class:`.grow.SeedGrower`'s last
    adaptive run) shows: :func:`region_reliability` on its regions' interiors, or None where
    fewer than two objects are seeded."""
    vals = run["values"]
    n_labels = len(vals)
    background = run["background"]
    free = [int(np.searchsorted(vals, background))] if background is not None else []
    seed_index, seed_vals = run["seed_index"], run["seed_vals"]
    seed_label = np.searchsorted(vals, seed_vals)
    if np.unique(seed_label[~np.isin(seed_label, free)]).size < 2:
        return None
    bins = grower._bins
    idx, lab = region_samples(run["label"], grower._grid, seed_index, free, n_labels)
    at_seeds = np.stack([bins[f, seed_index] for f in range(bins.shape[0])])
    weight = gm.seed_weights(grower._ir[seed_index, 1])
    nll = _nll(at_seeds, seed_label, n_labels, grower._centres, grower._noise, weight)
    return region_reliability(nll, bins, idx, lab, n_labels, free=free)


def bounds(limit, pair):
    """The second pass's pair bounds: ``limit`` where it is at least :data:`TRUST_DROP` below
    the seeds' ``pair`` weights (None: all 1), else 1 (no bound); None where none is."""
    if limit is None:
        return None
    pair = np.ones_like(limit) if pair is None else np.asarray(pair, float)
    lowered = limit < pair - TRUST_DROP
    if not lowered.any():
        return None
    return np.where(lowered, limit, 1.0)


class SelfTrainGrow(DelegatingGrow):
    """The ``"adaptive-selftrain"`` grow body: one ``"adaptive"`` grower whose full grows are
    run a second time with the pair weights limited by :func:`first_pass_limit`.

    ``grower_class`` is :class:`.grow.SeedGrower` (passed in: this module does not import
    :mod:`.grow`); ``options`` are the adaptive options (None ones left out)."""

    base_method = BASE

    def __init__(self, grower_class, image, *, spacing=None, mask=None, options=None):
        super().__init__(grower_class, image, spacing=spacing, mask=mask, options=options)
        opts = {k: v for k, v in (options or {}).items() if v is not None}
        self.last_limit = None     # the (K, K) bounds the last full grow's second pass used
        grid = self.base._grid
        self.factor = (1, 1, 1)
        self.coarse = None         # the first pass's grower on the coarse grid (big volumes)
        if int(np.prod(grid)) > COARSE_ABOVE:
            self.factor = _coarse_factor(grid, COARSE_ABOVE)
        if any(k > 1 for k in self.factor):
            small, sp, cmask = coarse_grid(image, self.base.spacing, self.base.mask, self.factor)
            self.coarse = grower_class(small, spacing=sp, mask=cmask, method=BASE, **opts)

    def grow(self, seeds, values, existing, *, background=None, labels=None, overwrite=False,
             progress=None, cancel=None, model_only=()):
        """The adaptive grow of ``seeds``, a full one run again with the first pass's pair
        bounds (``values`` and ``existing`` as :meth:`.grow.SeedGrower.grow` checked them; the
        other arguments are its own)."""
        half = (lambda f: progress(0.5 * f)) if progress else None
        kw = {"background": background, "labels": labels, "overwrite": overwrite,
              "cancel": cancel, "model_only": model_only}
        if self.coarse is not None:
            return self._grow_after_coarse(seeds, values, progress, kw)
        self.base.pair_limit = None
        first = self.base.grow(seeds, progress=half, **kw)
        if self.base.last_was_incremental:       # the last second pass's costs, continued
            if progress:
                progress(1.0)
            return first
        limit = bounds(first_pass_limit(self.base, self.base._last), self.base._pair)
        if limit is None:
            self.last_limit = None
            if progress:
                progress(1.0)
            return first                          # no pair loses trust: the same grow again
        self.last_limit = limit
        self.base.pair_limit = limit
        self.base.reset_front()
        try:
            return self.base.grow(seeds, progress=(lambda f: progress(0.5 + 0.5 * f))
                                  if progress else None, **kw)
        finally:
            self.base.pair_limit = None

    def _coarse_limit(self, seeds, values, kw):
        """The bounds a full first grow on the coarse grid shows, indexed by the full grid's
        labels (``values``), or None (nothing lowered, or the seeds cannot grow there: a value
        whose seeds all fell into another value's blocks)."""
        small = _coarse_seeds(as_grid(np.asarray(seeds)), self.factor)
        labels = kw["labels"]
        small_labels = None if labels is None else _coarse_nearest(as_grid(np.asarray(labels)),
                                                                   self.factor)
        self.coarse.reset_front()          # always a full grow: a function of the seeds alone
        try:
            self.coarse.grow(small, **dict(kw, labels=small_labels))
        except SegmentationError:
            return None
        run = self.coarse._last
        limit = bounds(first_pass_limit(self.coarse, run), self.coarse._pair)
        if limit is None:
            return None
        vals = np.asarray(sorted(int(v) for v in values))
        at = np.searchsorted(vals, run["values"])          # coarse label -> full-grid label
        ok = (at < vals.size) & (vals[np.minimum(at, vals.size - 1)] == run["values"])
        out = np.ones((vals.size, vals.size))
        rows = np.flatnonzero(ok)
        out[np.ix_(at[rows], at[rows])] = limit[np.ix_(rows, rows)]
        return out if (out < 1.0).any() else None

    def _grow_after_coarse(self, seeds, values, progress, kw):
        """Big volumes: the first pass on the coarse grid, then one grow of the full grid with
        its bounds (a continued front keeps the costs it was fitted with, as adaptive's does)."""
        limit = self._coarse_limit(seeds, values, kw)
        self.base.pair_limit = limit
        try:
            out = self.base.grow(seeds, progress=progress, **kw)
        finally:
            self.base.pair_limit = None
        if not self.base.last_was_incremental:
            self.last_limit = limit
        return out


def body_for(grower, image, *, spacing, mask, options):
    """The ``"adaptive-selftrain"`` body of ``grower`` (a :class:`.grow.SeedGrower`)."""
    return SelfTrainGrow(type(grower), image, spacing=spacing, mask=mask, options=options)
