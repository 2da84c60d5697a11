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
of both sides.

Encoded as tables ``(K, F, B)`` of ``-cost`` for :func:`.grow_kernels.grow_front_mixed`.
docs/grow.md has the measurements that chose the weights.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi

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


def seed_weights(relief_at_seeds):
    """How much each seed voxel counts in its object's model: 1, or less where the relief (in
    noise steps) is high — there the voxel's smoothed features mix both sides of an edge."""
    r = np.asarray(relief_at_seeds, float)
    if EDGE_SCALE <= 0:
        return np.ones(r.shape)
    return 1.0 / (1.0 + (r / EDGE_SCALE) ** 2)


def margin_tables(bins_at_seeds, seed_label, n_labels, centres, noise, *, free=(),
                  weights=None, cap=None, seed_weight=None):
    """Tables ``(K, F, B)`` float32 of ``-weight · margin`` from the seeds' feature bins.

    ``bins_at_seeds`` is ``(F, S)`` (bin index of every seed voxel per feature),
    ``seed_label`` their label indices ``0..K-1``; labels in ``free`` get no model (cost 0) and
    do not count among the objects whose best fit sets the margin.
    """
    n_feat, n_bins = centres.shape
    weights = (MODEL_WEIGHT, TEXTURE_WEIGHT) if weights is None else weights
    cap = MARGIN_CAP if cap is None else cap
    tables = np.zeros((n_labels, n_feat, n_bins), np.float32)
    objects = [k for k in range(n_labels) if k not in free]
    if not objects:
        return tables
    for f in range(n_feat):
        width = float(centres[f, 1] - centres[f, 0]) if n_bins > 1 else 1.0
        hist = np.zeros((n_labels, n_bins))
        np.add.at(hist, (seed_label, bins_at_seeds[f]),
                  1.0 if seed_weight is None else seed_weight)
        kernel = max(_KERNEL_NOISE[min(f, len(_KERNEL_NOISE) - 1)] * noise / width, 1.0)
        hist = ndi.gaussian_filter1d(hist, kernel, axis=1, mode="constant")
        pooled = hist[objects].sum(axis=0)
        pooled /= max(pooled.sum(), 1e-12)
        if PRIOR_COUNT > 0:
            hist = hist + PRIOR_COUNT * pooled
        hist /= np.maximum(hist.sum(axis=1, keepdims=True), 1e-12)
        nll = -np.log((1.0 - _FLOOR) * hist + _FLOOR / n_bins)
        if REFERENCE == "pooled":
            best = -np.log((1.0 - _FLOOR) * pooled + _FLOOR / n_bins)
        else:
            best = nll[objects].min(axis=0)
        margin = np.clip(nll - best, 0.0, cap)
        margin[list(free)] = 0.0
        tables[:, f, :] = -weights[f] * margin
    return tables
