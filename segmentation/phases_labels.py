"""Phases 1.3–2.1 of :func:`segmentation.segment`: from the k centres to the object table.

Each phase works on the feature bundle :class:`segmentation.phases_features.Features`:
:func:`kmeans` writes ``f.labels`` (cluster per voxel), :func:`fisher` refines it,
:func:`edges` finds the voxels the vote leaves alone, :func:`recombine` votes and turns clusters
into object IDs, :func:`split` splits far-apart parts, :func:`objects` measures them.
"""

from __future__ import annotations

import numpy as np

from . import _kernels
from .edges import sobel_edges
from .fisher import fisher_refine
from .kmeans import kmeans_rounds
from .mrf import potts_icm
from .necks import inner_background, split_necks
from .objects import ObjectInfo, object_table
from .recombine import majority_vote
from .split import epsilon_split

_INVALID = 255  # label of the voxels outside the mask until 1.6 makes them ID 0


def kmeans(f, centres, k_eff, params, report, ph):
    """Phase 1.3: a few k-means rounds from the map's centres into ``f.labels`` (flat).

    Empty clusters are dropped and the rest ordered by brightness (outside the mask:
    ``_INVALID``).  Returns the centres in that order; writes ``report.k_used`` and
    ``report.kmeans_inertia``.
    """
    n_ch = f.n_ch
    fixed = None
    if report.bright_tail_voxels:  # anchor the tail centre (the brightest): a rare mode's mean
        # is dragged into the big neighbouring class's tail and the lesion is lost
        fixed = np.zeros(len(centres), np.bool_)
        fixed[int(np.argmax(centres[:, :n_ch].mean(1)))] = True
    labels, centres, counts, inertia = kmeans_rounds(f.X, centres, rounds=params.kmeans_rounds,
                                                     valid=f.valid, fixed=fixed,
                                                     cancel=ph.cancel, progress=ph.sub())
    report.kmeans_inertia = inertia
    # drop empty clusters and order the rest by brightness
    present = np.flatnonzero(counts > 0)
    order = present[np.argsort(centres[present, :n_ch].mean(1), kind="stable")]
    remap = np.full(256, _INVALID, np.uint8)
    remap[order] = np.arange(len(order), dtype=np.uint8)
    f.labels = remap[labels]
    del labels
    centres = centres[order]
    k_used = len(order)
    if k_used < k_eff:
        report.warnings.append(f"{k_eff - k_used} cluster(s) came out empty; using k={k_used}")
    report.k_used = k_used
    return centres


def fisher(f, centres, params, report, ph):
    """Phase 1.4 (optional): Fisher refinement of ``f.labels``; the centres of the clusters
    that kept voxels are refined in place (the vote's gate uses them).  Leaves ``f.labels``
    in the crop's shape."""
    k_used = report.k_used
    report.fisher_reading = params.fisher
    if params.fisher != "off" and k_used >= 2:
        cand = None
        if params.fisher_scope == "ambiguous":
            amb = np.empty(f.n, np.float32)
            _kernels.ambiguity(f.X, np.ones(f.n, np.bool_) if f.valid is None else f.valid,
                               centres, amb)
            cand = amb >= params.fisher_ambiguity
            del amb
        f.labels, info = fisher_refine(f.X, f.labels, k=k_used, reading=params.fisher,
                                       sweeps=params.fisher_sweeps, tol=params.fisher_tol,
                                       min_fraction=params.fisher_min_fraction, candidates=cand,
                                       nearest_only=params.fisher_targets == "nearest",
                                       cancel=ph.cancel, progress=ph.sub())
        report.j_before, report.j_after = info["j_before"], info["j_after"]
        report.fisher_moves = info["moves"]
        counts = info["counts"]
        centres[counts > 0] = info["centres"][counts > 0]  # refined (the vote gate uses them)
    f.labels = f.labels.reshape(f.shape)


def edges(f, params, report):
    """Phase 1.5: Sobel edges of the grey features into ``f.edges`` when the vote runs and
    ``params.edges`` asks for them; the grey features are dropped."""
    if params.edges and params.vote_iterations > 0:
        f.edges = sobel_edges(f.grey, threshold=params.edge_threshold, gap=params.edge_gap,
                              min_length=params.edge_min_length, mask=f.mask)
        report.edge_fraction = float(np.count_nonzero(f.edges)) / max(f.n_selected, 1)
    f.grey = None


def _compact_members(labels, cluster, least):
    """Voxels of ``cluster`` with at least ``least`` neighbours (8 in 2D, 26 in 3D) of it too.

    The bright-tail cluster (a lesion) is small: the plain vote erodes its whole surface layer
    pass after pass.  Its members that sit inside a compact blob are protected from the vote;
    isolated ones (noise in the tail of the bone intensities) are still voted away.
    """
    from scipy import ndimage as ndi

    mine = labels == cluster
    if not mine.any():
        return mine
    box = tuple(slice(max(int(i.min()) - 1, 0), int(i.max()) + 2) for i in np.nonzero(mine))
    sub = mine[box].astype(np.float32)
    n_nb = ndi.uniform_filter(sub, size=3, mode="constant") * np.float32(3 ** sub.ndim) - sub
    out = np.zeros_like(mine)
    out[box] = (sub > 0) & (n_nb >= least - 0.5)
    return out


def _background_to_zero(labels, k_used, params):
    """Clusters → object IDs (the background cluster and outside the mask → 0); returns the
    ID map and ``cluster_of`` (ID → cluster; ID 0: the background cluster, or -1)."""
    return background_ids(np.bincount(labels.ravel(), minlength=256), k_used, params)


def background_ids(counts, k_used, params):
    """:func:`_background_to_zero` from the label histogram ``counts`` (256 bins; the chunked
    engine sums it block by block): ``(id_of, cluster_of)``."""
    counts = np.asarray(counts)[:k_used]          # 255 (outside the mask) is dropped
    if params.background == "darkest":
        bg = 0
    elif params.background == "largest":
        bg = int(np.argmax(counts))
    else:
        bg = None
    id_of = np.zeros(256, np.uint8)  # cluster → object ID; invalid → 0
    cluster_of = [bg if bg is not None else -1]  # ID → cluster (ID 0: the background cluster)
    nxt = 1
    for c in range(k_used):
        if c == bg:
            continue
        id_of[c] = nxt
        cluster_of.append(c)
        nxt += 1
    return id_of, cluster_of


def recombine(f, centres, params, report, ph):
    """Phase 1.6: the spatial prior on ``f.labels`` — the majority vote, or the Potts field
    (``params.spatial_prior``; edges and a compact bright tail left alone) — then the inner
    background (``params.inner_background``) and clusters → object IDs with the background
    cluster → 0.  Drops ``f.edges`` and the features ``f.X``; returns ``cluster_of`` (object
    ID → cluster; an inner-background cluster is number 1, next to the background's 0, and
    the others move up one, so the clusters stay in brightness order)."""
    k_used = report.k_used
    if params.vote_iterations > 0 and report.bright_tail_voxels and params.tail_protect > 0:
        keep = _compact_members(f.labels, k_used - 1, params.tail_protect)
        report.tail_protected = int(np.count_nonzero(keep))
        f.edges = keep if f.edges is None else (f.edges | keep)
    if params.spatial_prior == "mrf" and k_used >= 2:
        f.labels, info = potts_icm(f.X.reshape(f.shape + (f.d,)), f.labels, k=k_used,
                                   beta=params.mrf_beta, iterations=params.mrf_iterations,
                                   invalid=_INVALID, protect=f.edges, cancel=ph.cancel)
        report.vote_changes = info["changes"]
    elif params.vote_iterations > 0:
        gated = params.vote_gate > 0
        f.labels, changes = majority_vote(
            f.labels, edges=f.edges, iterations=params.vote_iterations,
            min_votes=params.vote_min, invalid=_INVALID,
            features=f.X.reshape(f.shape + (f.d,)) if gated else None,
            centres=centres if gated else None, gate=params.vote_gate, cancel=ph.cancel,
            return_changes=True)
        report.vote_changes = changes
    f.edges = f.X = None
    n_clusters = k_used
    if params.inner_background and params.background == "darkest" and k_used >= 2:
        inner = inner_background(f.labels, 0, min_voxels=params.split_min_voxels,
                                 invalid=_INVALID if f.mask is not None else None)
        report.inner_background_voxels = int(np.count_nonzero(inner))
        if report.inner_background_voxels:  # it becomes cluster 1, the others move up one
            shift = np.arange(256, dtype=np.uint8)
            shift[1:k_used] += 1
            f.labels = shift[f.labels]
            f.labels[inner] = 1
            n_clusters += 1
    id_of, cluster_of = _background_to_zero(f.labels, n_clusters, params)
    f.labels = id_of[f.labels]
    return cluster_of


def with_inner_background(centres, report):
    """The centres with the inner background's (a copy of the background's) inserted as
    cluster 1 when :func:`recombine` made that cluster."""
    if report.inner_background_voxels:
        return np.vstack([centres[:1], centres[:1], centres[1:]])
    return centres


def split(f, cluster_of, spacing, params, report, ph):
    """Phase 1.6 (end): the epsilon split of ``f.labels``; returns ``cluster_of`` for the new
    IDs too."""
    if params.epsilon_mm is not None:
        f.labels, parent, created = epsilon_split(
            f.labels, epsilon_mm=params.epsilon_mm, spacing=spacing,
            min_fraction=params.split_min_fraction, min_voxels=params.split_min_voxels,
            cancel=ph.cancel, radius_fraction=params.split_radius_fraction)
        report.split_created = created
        cluster_of = [cluster_of[int(p)] for p in parent]
    if params.necks:
        f.labels, source, created = split_necks(f.labels, spacing=spacing,
                                                depth_mm=params.neck_depth_mm,
                                                min_voxels=params.split_min_voxels,
                                                cancel=ph.cancel)
        report.neck_split_created = created
        cluster_of = [cluster_of[int(p)] for p in source]
    return cluster_of


def objects(f, arr, cluster_of, spacing, spatial):
    """Phase 2.1: the object table on the input intensities (grey = mean of the channels), in
    the whole image's coordinates; returns ``(labels on the whole image, objects)``."""
    raw = arr[f.box]
    raw_grey = raw[..., 0] if f.n_ch == 1 else raw.mean(-1, dtype=np.float32)
    table = object_table(f.labels, raw_grey, spacing=spacing, cluster_of=cluster_of)
    offset = [s.start for s in f.box]
    if any(offset):
        table = [ObjectInfo(id=o.id, voxel_count=o.voxel_count, volume_ml=o.volume_ml,
                            bbox=(tuple(a + b for a, b in zip(o.bbox[0], offset)),
                                  tuple(a + b for a, b in zip(o.bbox[1], offset))),
                            centroid=tuple(a + b for a, b in zip(o.centroid, offset)),
                            mean_intensity=o.mean_intensity, cluster=o.cluster)
                 for o in table]
    labels = f.labels
    if f.mask is not None:
        full = np.zeros(spatial, labels.dtype)
        full[f.box] = labels
        labels = full
    return labels, table
