"""Phase 1.2, the step the paper leaves open: from a trained map to k cluster centres.

:func:`segmentation.som.codebook_centres` implements the single rules ("even", Ward,
hit-weighted k-means); :func:`map_centres` adds the bright-tail centre, tops up a map with too
few nodes, and for ``centres="select"`` keeps whichever of "even" and Ward gives the sample the
lower Davies–Bouldin index: "even" (k − 1 nodes evenly spaced in brightness order) keeps a small
class between two big ones on the 3D phantoms, where Ward merges it; on 2D scenes, where the
classes fill more of the image, "even" spends two centres on the largest class and Ward does not.
"""

from __future__ import annotations

import numpy as np

from .kmeans import kmeans_rounds
from .som import bright_tail_node, codebook_centres

SELECT_ROUNDS = 30  # k-means rounds on the SOM sample per candidate when centres="select"


def map_centres(data, codebook, hits, distinct, k_eff, params, n_ch, *, clip: bool):
    """k centres from a trained map (with the bright-tail centre), topped up from the sample
    (``clip``: the sample is still unclipped, before the bias-field correction).

    Returns ``(centres, info)``; ``info`` holds the :class:`SegmentReport` fields this step
    decides (``bright_tail_voxels``, ``centre_rule``, ``centre_scores``), for the caller to
    record once it keeps this map.

    ``centres="select"`` builds the "even" and the Ward centres, refines each with k-means on
    the SOM sample (``SELECT_ROUNDS`` rounds) and keeps the set with the lower
    Davies–Bouldin index of the sample's foreground clusters (Vesanto & Alhoniemi 2000 choose
    among codebook clusterings the same way).
    """
    data = np.clip(data, -1.0, 1.0) if clip else data
    tail = (bright_tail_node(data, codebook, hits, n_colour=n_ch) if params.bright_tail
            else None)
    info = {"bright_tail_voxels": 0 if tail is None else tail[1], "centre_rule": "",
            "centre_scores": {}}
    methods = ("even", "ward") if params.centres == "select" else (params.centres,)
    options = []
    for method in methods:
        centres = codebook_centres(codebook, hits, k_eff, method=method,
                                   hit_power=params.hit_power, n_colour=n_ch,
                                   background_first=params.background_first,
                                   tail=None if tail is None else tail[0],
                                   sample=data if params.tail_swap == "least_useful" else None)
        if len(centres) < k_eff:  # fewer nodes with hits than k: top up from the data sample
            extra = distinct[np.linspace(0, len(distinct) - 1, k_eff).astype(int)]
            centres = np.unique(np.concatenate([centres, extra]), axis=0)[:k_eff]
        options.append((method, centres))
    if len(options) == 1:
        return options[0][1], info
    scored = []
    for method, centres in options:
        db, cen = sample_davies_bouldin(data, centres, tail=tail is not None, n_colour=n_ch)
        scored.append((db, method, cen))
    db, method, centres = min(scored, key=lambda t: t[0])
    info["centre_rule"] = method
    info["centre_scores"] = {m: float(v) for v, m, _ in scored}
    return centres, info


def sample_davies_bouldin(data, centres, *, tail: bool, n_colour: int):
    """Davies–Bouldin index of the sample's foreground clusters after ``SELECT_ROUNDS`` k-means
    rounds from ``centres`` (the brightest held fixed if it is the bright-tail centre), and the
    refined centres."""
    fixed = None
    if tail:
        fixed = np.zeros(len(centres), np.bool_)
        fixed[int(np.argmax(np.asarray(centres)[:, :n_colour].mean(1)))] = True
    lab, cen, counts, _ = kmeans_rounds(data, centres, rounds=SELECT_ROUNDS, fixed=fixed)
    return davies_bouldin(data, lab, cen, counts, skip=(0,)), cen


def davies_bouldin(X, labels, centres, counts, *, skip=()) -> float:
    """Davies–Bouldin index (RMS scatter) of the clusters not in ``skip``; inf if one is empty.

    Lower is better: compact clusters far apart.  Splitting one class into two close clusters
    or merging two classes into one wide cluster both raise it.

    >>> X = np.array([[0.0], [0.1], [1.0], [1.1]], np.float32)
    >>> round(davies_bouldin(X, np.array([0, 0, 1, 1]), np.array([[0.05], [1.05]]), np.array([2, 2])), 3)
    0.1
    """
    use = [c for c in range(len(centres)) if c not in skip]
    if len(use) < 2:
        return 0.0
    if any(counts[c] == 0 for c in use):
        return float("inf")
    cen = np.asarray(centres, np.float64)
    scatter = np.zeros(len(cen))
    for c in use:
        diff = np.asarray(X[labels == c], np.float64) - cen[c]
        scatter[c] = np.sqrt(np.mean(np.sum(diff * diff, axis=1)))
    worst = []
    for i in use:
        worst.append(max((scatter[i] + scatter[j]) / max(np.linalg.norm(cen[i] - cen[j]), 1e-12)
                         for j in use if j != i))
    return float(np.mean(worst))
