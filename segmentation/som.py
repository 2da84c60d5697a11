"""Phase 1.2: the self-organising map that initialises the k-means centres (paper §3.1.2).

* :func:`init_codebook` — Fig. 8: node values evenly spaced from the smallest to the largest
  colour value (row-major node order), the same value in every colour band;
* :func:`train_som` — the two-stage schedule of eq. 1 on randomly drawn voxels;
* :func:`codebook_centres` — the paper does not say how a map gives k centres; we follow
  Vesanto & Alhoniemi (2000): drop nodes without hits, then cluster the remaining nodes,
  weighted by their hits (or Ward, or evenly spaced nodes);
* :func:`propose_k` — let the map choose k (Calinski–Harabasz over the weighted codebook).
"""

from __future__ import annotations

import numpy as np

from . import _kernels
from .errors import SegmentationError


def _check_data(data) -> np.ndarray:
    arr = np.asarray(data)
    if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] < 1:
        raise SegmentationError(f"SOM data must be (samples, features), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise SegmentationError("SOM data contains NaN or infinite values")
    return np.ascontiguousarray(arr, dtype=np.float32)


def init_codebook(data, rows: int, cols: int, *, n_colour: int | None = None) -> np.ndarray:
    """Initial codebook (rows*cols, d) per the paper's Fig. 8.

    The first ``n_colour`` features (default: all) are colour bands: their common lower bound is
    the smallest value over all bands, the upper bound the largest, and node ``i`` (row-major)
    gets ``lower + i · (upper − lower) / (rows·cols − 1)`` in every band.  Further features (the
    busyness factor) are spread the same way over their own range.

    >>> cb = init_codebook(np.array([[0.0], [1.0]]), 2, 3)
    >>> np.round(cb[:, 0].astype(float), 2).tolist()
    [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
    """
    arr = _check_data(data)
    n_nodes = rows * cols
    if n_nodes < 2:
        raise SegmentationError(f"SOM needs at least 2 nodes, got {rows}×{cols}")
    d = arr.shape[1]
    n_colour = d if n_colour is None else int(n_colour)
    steps = np.arange(n_nodes, dtype=np.float64)[:, None]
    lo = np.empty(d)
    hi = np.empty(d)
    lo[:n_colour] = arr[:, :n_colour].min()
    hi[:n_colour] = arr[:, :n_colour].max()
    if d > n_colour:
        lo[n_colour:] = arr[:, n_colour:].min(axis=0)
        hi[n_colour:] = arr[:, n_colour:].max(axis=0)
    interval = (hi - lo) / (n_nodes - 1)
    return (lo + steps * interval).astype(np.float32)


def train_som(data, *, rows: int = 8, cols: int = 8, steps: int = 20000, refine_steps: int = 10000,
              seed: int = 0, n_colour: int | None = None, codebook=None):
    """Train a rows×cols map on ``data`` rows drawn at random (eq. 1, two stages).

    Stage 1 (``steps`` samples): learning rate 0.9 → 0.1, neighbourhood radius from half the
    map size down to 1.  Stage 2 (``refine_steps``): rate 0.01, radius 1 (only the BMU moves).

    Returns
    -------
    codebook : ndarray (rows, cols, d) float32
    hits : ndarray (rows, cols) int64 — how many of ``data``'s rows each node wins
    quantisation_error : float — mean distance of a row to its best-matching node

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> x = np.concatenate([rng.normal(-0.5, 0.05, 500), rng.normal(0.5, 0.05, 500)])[:, None]
    >>> cb, hits, qe = train_som(x, rows=2, cols=2, steps=2000, refine_steps=500)
    >>> cb.shape, int(hits.sum()), qe < 0.1
    ((2, 2, 1), 1000, True)
    """
    arr = _check_data(data)
    cb = init_codebook(arr, rows, cols, n_colour=n_colour) if codebook is None else \
        np.array(codebook, np.float32).reshape(rows * cols, -1)
    rng = np.random.default_rng(seed)
    order = rng.integers(0, arr.shape[0], steps + refine_steps)
    radius0 = max(max(rows, cols) / 2.0, 1.0)
    _kernels.som_train(arr, cb, rows, cols, order, steps, 0.9, 0.1, 0.01, radius0)
    hits, qe = _kernels.som_hits(arr, cb)
    return cb.reshape(rows, cols, -1), hits.reshape(rows, cols), float(qe)


def _weighted_kmeans(nodes, w, init, iters=100):
    cen = init.copy()
    for _ in range(iters):
        d2 = ((nodes[:, None, :] - cen[None, :, :]) ** 2).sum(-1)
        lab = d2.argmin(1)
        new = cen.copy()
        for j in range(cen.shape[0]):
            sel = lab == j
            if w[sel].sum() > 0:
                new[j] = (nodes[sel] * w[sel, None]).sum(0) / w[sel].sum()
        if np.allclose(new, cen):
            break
        cen = new
    return cen, lab


def bright_tail_node(data, codebook, hits=None, *, n_colour: int | None = None, gap: float = 2.0,
                     min_fraction: float = 0.0003, min_count: int = 10,
                     node_share: float = 0.05, min_gap: float = 0.1):
    """A node for a bright mode the trained map did not reach, or None.

    Training pulls the map's extreme nodes towards the bulk of the data (Fig. 8 spans min..max,
    eq. 1 then follows density), so a rare bright tissue — a lesion, 0.1 % of the voxels —
    ends up with no node of its own and every codebook → centres rule merges it into the
    brightest big class.  Here the brightness ``b`` of each sample is the mean of its colour
    features; the brightest node (among those with at least ``node_share`` × the largest hit
    count, when ``hits`` is given: a stray node between two modes is no reference) and the
    samples nearest to it (in ``b``) give a robust spread
    ``sd = 1.4826 · median |b − b_node|``, and the samples brighter than
    ``b_node + max(gap · sd, min_gap)`` are the tail (``min_gap`` in feature units, where the
    features span [-1, 1]: 0.1 = 5 % of the range, so a very tight class's own upper tail is
    not taken for a mode).  If they are at least ``min_fraction`` of the
    samples and ``min_count`` in number, the tail's median (all features) is returned as a
    node, with its count as its hits.

    Returns
    -------
    (node (d,) float32, hits int) or None

    >>> rng = np.random.default_rng(0)
    >>> x = np.concatenate([rng.normal(0.0, 0.05, 5000), rng.normal(0.8, 0.02, 40)])[:, None]
    >>> node, n = bright_tail_node(x, np.array([[-0.1], [0.0], [0.1]]))
    >>> round(float(node[0]), 1), n > 30
    (0.8, True)
    >>> bright_tail_node(x[:5000], np.array([[-0.1], [0.0], [0.1]])) is None
    True
    """
    arr = _check_data(data)
    nodes = np.asarray(codebook, np.float64).reshape(-1, arr.shape[1])
    nc = arr.shape[1] if n_colour is None else int(n_colour)
    b = arr[:, :nc].mean(1, dtype=np.float64)
    nb = nodes[:, :nc].mean(1)
    if hits is not None:
        h = np.asarray(hits, np.float64).reshape(-1)
        nb = nb[h >= node_share * h.max()]
    nb = np.sort(nb)
    top = nb[-1]
    lower = 0.5 * (nb[-2] + top) if len(nb) > 1 else -np.inf
    near = b[b > lower]
    if near.size == 0:
        return None
    sd = 1.4826 * float(np.median(np.abs(near - top)))
    tail = b > top + max(gap * sd, min_gap)
    count = int(np.count_nonzero(tail))
    if count < max(min_count, min_fraction * arr.shape[0]):
        return None
    return np.median(arr[tail], axis=0).astype(np.float32), count


def _removal_cost(sample, centres):
    """Per centre: how much the sample's squared error grows if that centre is removed."""
    d2 = ((sample[:, None, :] - centres[None, :, :]) ** 2).sum(-1)
    two = np.partition(d2, 1, axis=1)[:, :2] if centres.shape[0] > 1 else d2
    nearest = d2.argmin(1)
    gain = two[:, 1] - two[:, 0] if centres.shape[0] > 1 else two[:, 0]
    return np.bincount(nearest, weights=gain, minlength=centres.shape[0])


def codebook_centres(codebook, hits, k: int, *, method: str = "weighted_kmeans",
                     hit_power: float = 1.0, n_colour: int | None = None,
                     background_first: bool = False, tail=None, sample=None) -> np.ndarray:
    """k cluster centres (k, d) from a trained map, sorted by brightness.

    Nodes without hits are dropped.  ``"weighted_kmeans"``: k-means over the nodes weighted by
    ``hits ** hit_power``, started from the nodes at evenly spaced weighted quantiles of
    brightness (the mean of the colour features); ``"ward"``: Ward linkage of the nodes, then
    the hit-weighted mean of each group; ``"even"``: k nodes evenly spaced in the
    brightness-sorted node list.  If fewer than k nodes have hits, all of them are returned.

    ``background_first=True`` spends exactly one centre on the dominant dark mode: a
    hit-weighted 2-means over the nodes separates the darkest group (air in CT, the backdrop of
    a photo); its hit-weighted mean is the first centre and the other k − 1 centres come from the
    remaining nodes by ``method``.  Without it, a background holding most voxels draws several
    centres (dense nodes dominate), and the foreground loses classes.

    ``tail`` (a node from :func:`bright_tail_node`, or None) is a rare bright mode the map did
    not reach: it gets a centre of its own, and of the k centres the map gives, the least useful
    one is given up — the one whose removal raises the squared error of ``sample`` (rows of
    features, e.g. the map's training sample) least; without a sample, the darkest foreground
    one (the "even" rule puts it on the partial-volume ramp between background and tissue).
    The background centre is never given up (needs k >= 3 with ``background_first``, k >= 2
    without).

    >>> cb = np.array([[[-1.0], [-0.9], [0.0], [0.9]]])
    >>> codebook_centres(cb, np.array([[10, 10, 0, 5]]), 2, hit_power=1.0).ravel().tolist()
    [-0.949999988079071, 0.8999999761581421]
    """
    cb = np.asarray(codebook, np.float32)
    d = cb.shape[-1]
    nodes = cb.reshape(-1, d)
    h = np.asarray(hits).reshape(-1)
    if h.shape[0] != nodes.shape[0]:
        raise SegmentationError(f"codebook_centres: codebook has {nodes.shape[0]} nodes but hits "
                                f"has shape {np.asarray(hits).shape}")
    if k < 1:
        raise SegmentationError(f"codebook_centres: k must be >= 1, got {k}")
    keep = h > 0
    nodes, h = nodes[keep].astype(np.float64), h[keep].astype(np.float64)
    nc = d if n_colour is None else n_colour
    bright = nodes[:, :nc].mean(1)
    order = np.argsort(bright, kind="stable")
    nodes, h, bright = nodes[order], h[order], bright[order]
    if tail is not None and k >= (3 if background_first else 2):
        others = codebook_centres(nodes[None].astype(np.float32), h[None], k, method=method,
                                  hit_power=hit_power, n_colour=nc,
                                  background_first=background_first).astype(np.float64)
        first = 1 if background_first else 0  # the background centre is never given up
        if len(others) <= first:  # the map gave no foreground centre to give up
            drop = None
        elif sample is None:  # the darkest foreground one: the "even" rule puts it on the
            drop = first      # sparse partial-volume ramp between background and tissue
        else:
            drop = first + int(np.argmin(_removal_cost(np.asarray(sample, np.float64),
                                                       np.vstack([others, np.reshape(tail, (1, d))]))
                                         [first:len(others)]))
        if drop is not None:
            others = np.delete(others, drop, axis=0)
        t = np.asarray(tail, np.float64).reshape(1, d)
        cen = np.vstack([others.astype(np.float64), t])
        return cen[np.argsort(cen[:, :nc].mean(1), kind="stable")].astype(np.float32)
    if len(nodes) <= k:
        return nodes.astype(np.float32)
    if background_first and k >= 2:
        # 2-means on brightness, hit-weighted, from the extremes
        c0, c1 = bright[0], bright[-1]
        for _ in range(100):
            dark = np.abs(bright - c0) <= np.abs(bright - c1)
            n0, n1 = (h[dark] * bright[dark]).sum() / h[dark].sum(), \
                (h[~dark] * bright[~dark]).sum() / h[~dark].sum()
            if n0 == c0 and n1 == c1:
                break
            c0, c1 = n0, n1
        rest = ~dark
        if rest.sum() >= k - 1 and dark.sum() >= 1:
            bg = (nodes[dark] * h[dark, None]).sum(0) / h[dark].sum()
            others = codebook_centres(nodes[rest][None].astype(np.float32), h[rest][None], k - 1,
                                      method=method, hit_power=hit_power, n_colour=nc)
            cen = np.vstack([bg[None], others.astype(np.float64)])
            return cen[np.argsort(cen[:, :nc].mean(1), kind="stable")].astype(np.float32)
    w = h ** hit_power
    if method == "even":
        idx = np.round(np.linspace(0, len(nodes) - 1, k)).astype(int)
        cen = nodes[idx]
    elif method == "even_mid":
        idx = np.floor((np.arange(k) + 0.5) * len(nodes) / k).astype(int)
        cen = nodes[idx]
    elif method == "ward":
        from scipy.cluster.hierarchy import fcluster, linkage

        groups = fcluster(linkage(nodes, method="ward"), k, criterion="maxclust")
        cen = np.array([(nodes[groups == g] * w[groups == g, None]).sum(0) / w[groups == g].sum()
                        for g in np.unique(groups)])
    elif method == "weighted_kmeans":
        cum = np.cumsum(w) / w.sum()
        idx = np.searchsorted(cum, (np.arange(k) + 0.5) / k)
        idx = np.minimum(idx, len(nodes) - 1)
        # distinct starting nodes even when one heavy node spans several quantiles
        for j in range(1, k):
            idx[j] = max(idx[j], idx[j - 1] + 1)
        idx = np.minimum(idx, len(nodes) - 1)
        cen, _ = _weighted_kmeans(nodes, w, nodes[idx])
    else:
        raise SegmentationError(f"codebook_centres: unknown method {method!r}")
    cen = cen[np.argsort(cen[:, :nc].mean(1), kind="stable")]
    return cen.astype(np.float32)


def propose_k(codebook, hits, *, k_max: int = 10, hit_power: float = 1.0) -> int:
    """The k in 2..k_max with the best hit-weighted Calinski–Harabasz index over the codebook.

    >>> cb = np.array([[[-0.9], [-0.8], [0.0], [0.1], [0.8], [0.9]]])
    >>> propose_k(cb, np.ones((1, 6)), k_max=4)
    3
    """
    cb = np.asarray(codebook, np.float64)
    d = cb.shape[-1]
    nodes = cb.reshape(-1, d)
    h = np.asarray(hits, np.float64).reshape(-1)
    keep = h > 0
    nodes, w = nodes[keep], h[keep] ** hit_power
    if len(nodes) < 3:
        return max(2, len(nodes))
    mean = (nodes * w[:, None]).sum(0) / w.sum()
    best_k, best_ch = 2, -np.inf
    for k in range(2, min(k_max, len(nodes) - 1) + 1):
        cen = codebook_centres(nodes[None], h[keep][None], k, method="weighted_kmeans",
                               hit_power=hit_power).astype(np.float64)
        lab = ((nodes[:, None, :] - cen[None]) ** 2).sum(-1).argmin(1)
        within = sum((w[lab == j, None] * (nodes[lab == j] - cen[j]) ** 2).sum()
                     for j in range(len(cen)))
        between = sum(w[lab == j].sum() * ((cen[j] - mean) ** 2).sum() for j in range(len(cen)))
        n = w.sum()
        if within <= 1e-12:
            return k
        ch = (between / (k - 1)) / (within / max(n - k, 1e-12))
        if ch > best_ch:
            best_k, best_ch = k, ch
    return best_k
