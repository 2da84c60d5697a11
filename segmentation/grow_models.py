"""Per-object intensity/texture models of the ``"adaptive"`` grow, refitted from every seed.

Each seeded object gets, per feature (smoothed intensity, local standard deviation: the
quantised bins of :mod:`.grow_features`), a histogram of its seed voxels smoothed by a kernel
of about one noise step, mixed with a small uniform floor.  The cost of label ``l`` at a voxel
is its *margin*: how much worse ``l`` explains the voxel's bins than the best-explaining object,
``-log p_l(b) + min_k log p_k(b)``, clipped to ``cap`` and summed over the features with their
weights.  So the cost is 0 wherever the objects' models overlap (intensity cannot tell them
apart; the flood's ridges and the path decide) and grows where the models separate — the flood
cost is weighted by how well the objects' models separate, per voxel.  The background value
has no model (its dots sit far from the objects, in air or empty space, and say nothing about
the tissue next to an organ): its cost is 0.

Seed voxels on edges count less (:func:`seed_weights`): their smoothed features are a mixture
of both sides.  And a pair of objects whose models cannot tell their own held-out seeds apart
(:func:`pair_reliability`, leave-one-fold-out on the seeds: no truth needed) weighs less in
each other's margin: ``max_k R[l, k] · (-log p_l(b) + log p_k(b))⁺``.

Encoded as tables ``(K, F, B)`` of ``-cost`` for :func:`.grow_kernels.grow_front_mixed`.
docs/grow.md has the measurements that chose the weights.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy import ndimage as ndi

from . import grow_kernels as gk

MODEL_WEIGHT = 1.0          # weight of the intensity margin (noise-step units of the path)
TEXTURE_WEIGHT = 0.3        # weight of the local-std margin
MARGIN_CAP = 8.0            # a voxel's margin is clipped here (≈ e^8 likelihood ratio)
_FLOOR = 1e-3               # uniform mixture weight: a bin no seed has is unlikely, not impossible
_KERNEL_NOISE = (1.0, 0.5)  # histogram smoothing per feature, in noise steps
# Variants measured against the drops of correction rounds (docs/grow.md, "Why rounds drop";
# neither holds up, so both are off): the margin against the pooled histogram of all objects'
# seeds instead of the best-explaining object (a refit of one object then moves only its own
# costs), and a prior of PRIOR_COUNT seed voxels' worth of that pooled histogram mixed into each
# object's (a few new seeds move a model less).
REFERENCE = "best"          # "best" or "pooled"
PRIOR_COUNT = 0.0
# A seed voxel counts 1 / (1 + (relief / EDGE_SCALE)²) in its object's model (relief in noise
# steps; 0 = every seed counts 1): corrective discs sit on errors, i.e. near edges, where the
# smoothed features mix both sides, and a model refitted on them moved boundaries far from the
# disc.  10 chosen on the tuning cases: correction rounds that lowered the mean Dice 7 → 4 of 44,
# held out 10 → 5 of 60 (docs/grow.md, "Why rounds drop").
EDGE_SCALE = 10.0
# How far the models of two objects are trusted to tell them apart: the held-out accuracy of
# the two-way choice on their own seeds (:func:`pair_reliability`, N_FOLDS folds), 0 at chance,
# full at PAIR_FULL of the way from chance to all right; each object's margin against the other
# is scaled by it.  Three discs per object in a run of equal-looking nuclei gave models that
# separated them by noise.  PAIR_FULL 0.7 chosen on the tuning cases (docs/grow.md, "How well
# the models separate"); 0 switches the weighting off (every pair trusted).
PAIR_FULL = 0.7
N_FOLDS = 3


def seed_weights(relief_at_seeds):
    """How much each seed voxel counts in its object's model: 1, or less where the relief (in
    noise steps) is high — there the voxel's smoothed features mix both sides of an edge."""
    r = np.asarray(relief_at_seeds, float)
    if EDGE_SCALE <= 0:
        return np.ones(r.shape)
    return 1.0 / (1.0 + (r / EDGE_SCALE) ** 2)


#: the widest histogram kernel, in histogram lengths (σ; see :func:`_histograms`)
MAX_KERNEL_BINS = 100


def _histograms(bins_at_seeds, seed_label, n_labels, centres, noise, seed_weight, f):
    """Object ``f``-feature histograms from the given seeds, smoothed (not normalised)."""
    n_bins = centres.shape[1]
    width = float(centres[f, 1] - centres[f, 0]) if n_bins > 1 else 1.0
    # bincount adds in the seeds' order, as np.add.at did: the same sums, without its overhead
    flat = seed_label.astype(np.int64) * n_bins + bins_at_seeds[f]
    weight = None if seed_weight is None else np.asarray(seed_weight, float)
    if weight is not None and weight.shape != flat.shape:
        weight = np.broadcast_to(weight, flat.shape)
    hist = np.bincount(flat, weight, minlength=n_labels * n_bins).astype(float, copy=False)
    hist = hist.reshape(n_labels, n_bins)
    kernel = max(_KERNEL_NOISE[min(f, len(_KERNEL_NOISE) - 1)] * noise / width, 1.0)
    # a feature of near-zero range (a 2×2×2 volume) made σ ~1e9 bins and the kernel 16-259 GB;
    # beyond MAX_KERNEL_BINS·n_bins the smoothed histogram is flat within 1e-4 anyway
    kernel = min(kernel, MAX_KERNEL_BINS * max(n_bins, 1))
    # = ndi.gaussian_filter1d(hist, kernel, axis=1, mode="constant"), bit for bit, at the cost
    # of the filled bins, not of the kernel's width (up to hundreds of bins): test_grow_fused
    return gk.smooth_sparse_rows(np.ascontiguousarray(hist, float), _half_kernel(kernel))


@functools.lru_cache(maxsize=64)
def _half_kernel(sigma):
    """scipy's Gaussian weights for σ (default truncation), centre first: the filter's own
    response to a unit impulse, so they are the very numbers its correlation uses.  Kept per
    σ (read-only): a grow's fits ask for the same two kernels eight times."""
    radius = int(4.0 * sigma + 0.5)
    impulse = np.zeros(2 * radius + 1)
    impulse[radius] = 1.0
    out = ndi.gaussian_filter1d(impulse, sigma, mode="constant")[radius:].copy()
    out.setflags(write=False)
    return out


def seed_folds(coords, seed_label, n_folds=None):
    """Fold (0..n_folds-1) of every seed voxel: per object, its seeds cut into ``n_folds``
    runs along the axis on which they spread most (strokes drawn apart fall in different
    folds, so a fold held out is a stroke the others must predict)."""
    n_folds = N_FOLDS if n_folds is None else n_folds
    coords = np.asarray(coords, np.int64)
    n = seed_label.shape[0]
    folds = np.zeros(n, np.int64)
    if n == 0:
        return folds
    # all objects at once: group the seeds by object, find each object's widest axis, then
    # sort by (object, coordinate on its axis), ties in the seeds' order (a stable sort)
    by_label = np.argsort(seed_label, kind="stable")
    lab_sorted = seed_label[by_label]
    starts = np.flatnonzero(np.r_[True, lab_sorted[1:] != lab_sorted[:-1]])
    c = coords[:, by_label]
    extent = np.maximum.reduceat(c, starts, axis=1) - np.minimum.reduceat(c, starts, axis=1)
    axis = np.argmax(extent, axis=0)                       # per object group
    group = np.repeat(np.arange(starts.size), np.diff(np.r_[starts, n]))
    key = c[axis[group], np.arange(n)]
    order = np.lexsort((key, group))                       # stable: ties keep the seeds' order
    size = np.diff(np.r_[starts, n])[group]
    rank = np.arange(n) - starts[group]
    folds[by_label[order]] = rank * n_folds // size
    return folds


def pair_reliability(bins_at_seeds, seed_label, n_labels, centres, noise, folds, *, free=(),
                     weights=None, seed_weight=None, full=None):
    """``(K, K)``: how well the models of objects ``l`` and ``k`` tell their held-out seeds
    apart.  Each fold's seeds are classified by models fitted on the other folds (the
    histograms of :func:`margin_tables`, naive Bayes over the features); for a pair, the
    balanced accuracy of the two-way choice rescaled so chance (0.5) is 0 and ``full`` of the
    way to all right (default :data:`PAIR_FULL`) is 1.  Pairs with a label in ``free``, and
    pairs whose objects have no held-out seeds, get 1."""
    full = PAIR_FULL if full is None else full
    weights = (MODEL_WEIGHT, TEXTURE_WEIGHT) if weights is None else weights
    objects = np.array([k for k in range(n_labels) if k not in free], np.int64)
    out = np.ones((n_labels, n_labels))
    if objects.size < 2:
        return out
    sw = np.ones(seed_label.shape[0]) if seed_weight is None else np.asarray(seed_weight, float)
    is_object = np.zeros(n_labels, bool)
    is_object[objects] = True
    is_obj = is_object[seed_label]   # = np.isin(seed_label, objects), by a table lookup
    right = np.zeros((n_labels, n_labels))   # right[l, k]: l's held-out seeds l explains better
    total = np.zeros(n_labels)
    n_bins = centres.shape[1]
    for k in np.unique(folds[is_obj]):
        test = np.flatnonzero(is_obj & (folds == k))
        train = is_obj & (folds != k)
        nll = np.empty((centres.shape[0], n_labels, n_bins))
        for f in range(centres.shape[0]):
            hist = _histograms(bins_at_seeds[:, train], seed_label[train], n_labels, centres,
                               noise, sw[train], f)
            hist /= np.maximum(hist.sum(axis=1, keepdims=True), 1e-12)
            nll[f] = -np.log((1.0 - _FLOOR) * hist + _FLOOR / n_bins)
        # each held-out seed scored by every label's model, and the two-way wins counted
        gk.add_fold_wins(right, total, nll, np.asarray(weights, float),
                         np.ascontiguousarray(bins_at_seeds[:, test]),
                         seed_label[test].astype(np.int64), np.ascontiguousarray(sw[test]))
    acc = right / np.maximum(total[:, None], 1e-12)
    seen = total > 0
    pair = np.where(seen[:, None] & seen[None, :], 0.5 * (acc + acc.T), 1.0)
    rel = np.clip((2.0 * pair - 1.0) / max(full, 1e-12), 0.0, 1.0)
    sub = np.ix_(objects, objects)
    out[sub] = rel[sub]
    return out


def margin_tables(bins_at_seeds, seed_label, n_labels, centres, noise, *, free=(),
                  weights=None, cap=None, seed_weight=None, pair_weight=None):
    """Tables ``(K, F, B)`` float32 of ``-weight · margin`` from the seeds' feature bins.

    ``bins_at_seeds`` is ``(F, S)`` (bin index of every seed voxel per feature),
    ``seed_label`` their label indices ``0..K-1``; labels in ``free`` get no model (cost 0) and
    do not count among the objects whose best fit sets the margin.  ``pair_weight`` ``(K, K)``
    (:func:`pair_reliability`): the margin of ``l`` is then ``max_k pair_weight[l, k] ·
    (nll_l - nll_k)⁺`` over the objects ``k`` — all ones give the plain margin (and
    :data:`REFERENCE` is not used).
    """
    n_feat, n_bins = centres.shape
    weights = (MODEL_WEIGHT, TEXTURE_WEIGHT) if weights is None else weights
    cap = MARGIN_CAP if cap is None else cap
    tables = np.zeros((n_labels, n_feat, n_bins), np.float32)
    objects = [k for k in range(n_labels) if k not in free]
    if not objects:
        return tables
    is_free = np.zeros(n_labels, bool)
    is_free[list(free)] = True
    for f in range(n_feat):
        hist = _histograms(bins_at_seeds, seed_label, n_labels, centres, noise, seed_weight, f)
        pooled = hist[objects].sum(axis=0)
        pooled /= max(pooled.sum(), 1e-12)
        if PRIOR_COUNT > 0:
            hist = hist + PRIOR_COUNT * pooled
        hist /= np.maximum(hist.sum(axis=1, keepdims=True), 1e-12)
        nll = -np.log((1.0 - _FLOOR) * hist + _FLOOR / n_bins)
        if pair_weight is not None:   # max over the other objects of R[l, k] · (nll_l - nll_k)+
            margin = gk.pair_margin(nll, np.asarray(objects, np.int64),
                                    np.ascontiguousarray(pair_weight, float), float(cap),
                                    is_free)
        else:
            if REFERENCE == "pooled":
                best = -np.log((1.0 - _FLOOR) * pooled + _FLOOR / n_bins)
            else:
                best = nll[objects].min(axis=0)
            margin = np.clip(nll - best, 0.0, cap)
        margin[list(free)] = 0.0
        tables[:, f, :] = -weights[f] * margin
    return tables
