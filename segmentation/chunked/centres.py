"""Phase 1.2 (and 1.2b) chunked: the map, k and the k centres, on the gathered SOM sample.

Everything here runs on the client on the sample alone (60 000 voxels), as in memory: the same
indices (``phases_features._sample``), the same training, centre rule and bias-field fit — the
in-memory functions called in the order ``phases_features.som_centres`` calls them.  Only the
shading's application to every voxel is left to the blocks (:class:`.features.FeatureMap`).
"""

from __future__ import annotations

import numpy as np

from .. import phases_features as pf
from ..centres import map_centres
from ..som import propose_k, train_som


def _k_for_input(k_eff, raw_sample, count_distinct, report):
    """``phases_features._k_for_input`` on the sample; the exact count over the volume
    (``count_distinct()``, a pass over the blocks) only when the sample has fewer values."""
    n_distinct = len(np.unique(raw_sample))
    if n_distinct < k_eff:
        k_eff = pf.k_within_distinct(k_eff, count_distinct(), report)
    return k_eff


def som_centres(data, raw_sample, idx, fmap, k, params, report, count_distinct):
    """The map on ``data`` (the features at ``idx``, (m, 1), unclipped when ``fmap.shading``),
    k and the centres; accepts the shading field into ``fmap``.  Returns
    ``(centres, k_eff, codebook, hits)`` and fills the report as ``som_centres`` does."""
    n_ch, shading = 1, fmap.shading

    def train(sample):
        return train_som(sample, rows=params.som_rows, cols=params.som_cols,
                         steps=params.som_steps, refine_steps=params.som_refine_steps,
                         seed=params.seed, n_colour=n_ch)

    codebook, hits, qe = train(np.clip(data, -1.0, 1.0) if shading else data)
    k_eff = propose_k(codebook, hits, k_max=params.auto_k_max, hit_power=params.hit_power) \
        if k is None else int(k)
    k_eff = _k_for_input(k_eff, raw_sample, count_distinct, report)
    distinct = pf._distinct_rows(data)
    if len(distinct) <= k_eff:
        k_eff = len(distinct)
        centres = distinct[np.argsort(distinct[:, :n_ch].mean(1), kind="stable")].astype(np.float64)
    else:
        centres, info = map_centres(data, codebook, hits, distinct, k_eff, params, n_ch,
                                    clip=shading)
        if shading:
            codebook, hits, qe, centres, info = _correct_shading(
                data, idx, (codebook, hits, qe, centres, info), k_eff, params, fmap, report,
                train)
        for name, value in info.items():
            setattr(report, name, value)
        if getattr(params, "centre_init", None) == "hu":
            centres = pf.hu_start(centres, k_eff, report)
    report.som_quantisation_error = qe
    report.som_nodes_with_hits = int(np.count_nonzero(hits))
    return centres, k_eff, codebook, hits


def _correct_shading(data, idx, first, k_eff, params, fmap, report, train):
    """``phases_features._correct_shading`` with the field's application deferred: an
    accepted field goes into ``fmap`` (its range is measured over the grid later)."""
    coef, bounds, refit, note = pf.shading_refit(data, idx, fmap.shape, first, k_eff, params,
                                                 1, train)
    if refit is not None:
        fmap.coef, fmap.bounds = coef, bounds
        fmap.degree, fmap.log_field = params.bias_degree, params.bias_method == "sharpen"
        return refit
    report.bias_note = note
    return first
