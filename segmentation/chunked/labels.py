"""Phases 1.3, 1.4 and the vote of 1.6, chunked, on the in-memory kernels.

* k-means (1.3): each round is one task per block running ``_kernels.kmeans_assign`` on the
  block's features; the client adds the blocks' sums and counts in block order and moves the
  centres exactly as ``kmeans.kmeans_rounds`` does.  Differs from memory only in the order the
  float sums are added (last bits of the centres).
* Fisher (1.4): ``_kernels.fisher_sweep`` is sequential by design (every move changes the
  statistics the next voxel sees), so each sweep is a chain of tasks that hands the global
  counts, sums and sums of squares (a few hundred bytes) from task to task; J is the global
  criterion throughout and the guard is global.  The order matters a lot — the guard lets the
  first 20 % of a cluster's voxels met be moved — so the chain runs over slabs one block thick
  and the whole of axes 1 and 2, which visits the voxels in memory's raster order, whenever
  such a slab fits the worker budget; only beyond that does it go block by block (on a 96³
  phantom with a shading ramp that changed 4.7 % of the voxels: see docs/scale.md).
* Majority vote (1.6): Jacobi passes, so a halo as deep as the passes (+1 for the bright-tail
  protection's neighbour count) makes every block exact.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import _kernels
from ..fisher import _CHUNK as _FISHER_CHUNK
from ..fisher import READINGS
from ..phases_labels import _INVALID, _compact_members
# phases_labels._background_to_zero from the label histogram the blocks sum: (id_of, cluster_of)
from ..phases_labels import background_ids as background_to_zero  # noqa: F401 - engine's
from ..recombine import majority_vote
from ._blocks import Store, ordered_sum, run_tasks


def _features(filt: Store, region, fmap):
    return fmap(filt.read(region), region)


def _assign(X, cen):
    labels = np.full(X.shape[0], _INVALID, np.uint8)
    sums, counts, inert = _kernels.kmeans_assign(X, np.ones(X.shape[0], np.bool_), cen, labels)
    return labels, sums, counts, float(inert)


def _round_block(filt, region, fmap, cen, final):
    X = _features(filt, region, fmap)
    labels, sums, counts, inert = _assign(X, cen)
    if not final:
        return sums, counts, inert
    cnt, S, Q = _kernels.fisher_stats(X, labels, cen.shape[0], _INVALID)
    return sums, counts, inert, cnt, S, Q


def kmeans(filt, fmap, centres, params, report, ph):
    """Phase 1.3 chunked (``phases_labels.kmeans`` + ``kmeans.kmeans_rounds``): returns
    ``(centres in brightness order, cen (the final centres, assignment order), remap,
    (cnt, S, Q) of the final assignment after the remap)``; fills ``report.k_used`` and
    ``report.kmeans_inertia``."""
    import dask

    n_ch = 1
    fixed = None
    if report.bright_tail_voxels:
        fixed = np.zeros(len(centres), np.bool_)
        fixed[int(np.argmax(centres[:, :n_ch].mean(1)))] = True
    cen = np.ascontiguousarray(centres, np.float64)
    rounds = params.kmeans_rounds
    inertia = []
    for r in range(rounds + 1):
        final = r == rounds
        tasks = [dask.delayed(_round_block, pure=False)(filt, region, fmap, cen, final)
                 for _, region in filt.grid.blocks()]
        parts = run_tasks(tasks, lambda f, r=r: ph.tick((r + f) / (rounds + 1)), ph.cancel)
        sums, counts = ordered_sum([p[0] for p in parts]), ordered_sum([p[1] for p in parts])
        inertia.append(float(sum(p[2] for p in parts)))
        if final:
            stats = tuple(ordered_sum([p[i] for p in parts]) for i in (3, 4, 5))
            break
        nz = counts > 0
        if fixed is not None:
            nz &= ~fixed
        cen = cen.copy()
        cen[nz] = sums[nz] / counts[nz, None]
    report.kmeans_inertia = inertia
    present = np.flatnonzero(counts > 0)
    order = present[np.argsort(cen[present, :n_ch].mean(1), kind="stable")]
    remap = np.full(256, _INVALID, np.uint8)
    remap[order] = np.arange(len(order), dtype=np.uint8)
    k_used = len(order)
    if k_used < len(centres):
        report.warnings.append(f"{len(centres) - k_used} cluster(s) came out empty; using "
                               f"k={k_used}")
    report.k_used = k_used
    cnt, S, Q = (a[order] for a in stats)
    return cen[order], cen, remap, (cnt, S, Q)


def _labels_block(filt, region, fmap, cen, remap, src):
    """The block's labels: read from ``src`` (a Store), or the k-means assignment."""
    if src is not None:
        return src.read(region).reshape(-1)
    return remap[_assign(_features(filt, region, fmap), cen)[0]]


def _write_assignment(filt, region, fmap, cen, remap, out):
    out.write(region, _labels_block(filt, region, fmap, cen, remap, None).reshape(
        tuple(s.stop - s.start for s in region)))


def assignment(filt, fmap, cen, remap, out: Store, ph):
    """Write the final k-means labels (brightness order) into ``out``."""
    import dask

    run_tasks([dask.delayed(_write_assignment, pure=False)(filt, region, fmap, cen, remap, out)
               for _, region in filt.grid.blocks()], ph.tick, ph.cancel)


def _sweep_block(filt, region, fmap, cen, remap, src, out, carry, consts):
    """One task of a Fisher sweep over ``region``; ``carry`` = (cnt, S, Q, j) after the
    previous task.  The kernel runs on runs of rows cut where memory's sweep cuts them (every
    2²⁰ rows of the raster order, ``fisher._CHUNK``) and at the region's ends; the features
    are made run by run, so the task holds little beyond the filtered values and labels."""
    cnt, S, Q = (np.array(a, copy=True) for a in carry[:3])
    reading, min_size, amb_centres, threshold, nearest = consts
    shape = tuple(s.stop - s.start for s in region)
    values = filt.read(region)
    if src is not None:
        labels = np.ascontiguousarray(src.read(region).reshape(-1), np.uint8)
    plane = int(np.prod(shape[1:]))
    if src is None:  # the k-means assignment, a few planes at a time
        labels = np.empty(values.size, np.uint8)
        step = max(1, _FISHER_CHUNK // plane)
        for p0 in range(0, shape[0], step):
            p1 = min(p0 + step, shape[0])
            sub = (slice(region[0].start + p0, region[0].start + p1),) + tuple(region[1:])
            labels[p0 * plane:p1 * plane] = remap[_assign(fmap(values[p0:p1], sub), cen)[0]]
    full_rows = region[1].stop - region[1].start == filt.grid.shape[1] and \
        region[2].stop - region[2].start == filt.grid.shape[2]
    start = region[0].start * plane if full_rows else 0  # global raster row of the first one
    cuts = sorted({0, labels.size} | ({c - start for c in range(
        (start // _FISHER_CHUNK + 1) * _FISHER_CHUNK, start + labels.size, _FISHER_CHUNK)}
        if full_rows else set()))
    moves, j = 0, carry[3]
    for a, b in zip(cuts[:-1], cuts[1:]):
        p0, p1 = a // plane, -(-b // plane)
        sub = (slice(region[0].start + p0, region[0].start + p1),) + tuple(region[1:])
        X = fmap(values[p0:p1], sub)[a - p0 * plane:b - p0 * plane]
        X = np.ascontiguousarray(X)
        cand = np.zeros(0, np.bool_)
        if amb_centres is not None:  # fisher_scope="ambiguous"
            amb = np.empty(X.shape[0], np.float32)
            _kernels.ambiguity(X, np.ones(X.shape[0], np.bool_), amb_centres, amb)
            cand = amb >= threshold
        m, j = _kernels.fisher_sweep(X, labels[a:b], cnt, S, Q, reading, min_size, cand, 0.0,
                                     _INVALID, 0, X.shape[0], nearest)
        moves += int(m)
    out.write(region, labels.reshape(shape))
    return cnt, S, Q, float(j), int(moves)


#: bytes a Fisher task holds per voxel of its slab (filtered values and labels; the features
#: are made 2²⁰ rows at a time)
FISHER_BYTES_PER_VOXEL = 6


def fisher_regions(grid, budget_bytes: int):
    """``(order, regions)`` of the Fisher chain: ``"raster"`` — slabs one block thick and the
    whole of axes 1 and 2, so the sweep visits the voxels in the in-memory raster order — when
    such a slab fits in ``budget_bytes``; else ``"blocks"`` (the blocks in C order)."""
    slab = grid.chunks[0] * grid.shape[1] * grid.shape[2] * FISHER_BYTES_PER_VOXEL
    if slab <= budget_bytes:
        return "raster", [(slice(i * grid.chunks[0], min((i + 1) * grid.chunks[0], grid.shape[0])),
                           slice(0, grid.shape[1]), slice(0, grid.shape[2]))
                          for i in range(grid.counts[0])]
    return "blocks", [region for _, region in grid.blocks()]


def fisher(filt, fmap, centres, cen, remap, stats, stores, params, report, ph, *,
           budget_bytes: int = 1 << 30):
    """Phase 1.4 chunked (``phases_labels.fisher`` + ``fisher.fisher_refine``): sweeps as chains
    of tasks over ``stores`` (two scratch label stores, used in turn), on raster slabs when they
    fit in ``budget_bytes`` (:func:`fisher_regions`).  Returns ``(store holding the labels,
    order)``; refines ``centres`` in place."""
    import dask

    k_used = report.k_used
    report.fisher_reading = params.fisher
    if params.fisher == "off" or k_used < 2 or params.fisher_sweeps == 0:
        assignment(filt, fmap, cen, remap, stores[0], ph)
        return stores[0], "off"
    order, regions = fisher_regions(filt.grid, budget_bytes)
    r = READINGS[params.fisher]
    cnt, S, Q = stats
    j = float(_kernels.fisher_j(cnt, S, Q, r))
    j0 = j
    min_size = np.maximum(1.0, float(params.fisher_min_fraction) * cnt)
    amb = np.ascontiguousarray(centres, np.float64) if params.fisher_scope == "ambiguous" else None
    consts = (r, min_size, amb, np.float32(params.fisher_ambiguity),
              params.fisher_targets == "nearest")
    src, total = None, 0
    sweeps = params.fisher_sweeps
    for s in range(sweeps):
        out = stores[s % 2]
        j_start = j
        carry = (cnt, S, Q, j)
        tasks = []
        for region in regions:
            carry = dask.delayed(_sweep_block, pure=False)(filt, region, fmap, cen, remap, src,
                                                          out, carry, consts)
            tasks.append(carry)
        parts = run_tasks(tasks, lambda f, s=s: ph.tick((s + f) / sweeps), ph.cancel)
        cnt, S, Q, j = parts[-1][:4]
        total += sum(p[4] for p in parts)
        src = out
        if j - j_start <= params.fisher_tol * abs(j_start):
            break
    report.j_before, report.j_after, report.fisher_moves = j0, float(j), int(total)
    nz = cnt > 0
    centres[nz] = S[nz] / cnt[nz, None]
    return src, order


def _vote_block(src, out, region, depth, params, tail, k_used):
    lab, inner = src.read_padded(region, depth)
    keep = _compact_members(lab, k_used - 1, params.tail_protect) if tail else None
    changes = []
    for _ in range(params.vote_iterations):
        new = majority_vote(lab, edges=keep, iterations=1, min_votes=params.vote_min,
                            invalid=_INVALID)
        changes.append(int(np.count_nonzero(new[inner] != lab[inner])))
        lab = new
    core = lab[inner]
    out.write(region, core)
    protected = 0 if keep is None else int(np.count_nonzero(keep[inner]))
    return changes, protected, np.bincount(core.ravel(), minlength=256)


def vote(src: Store, out: Store, params, report, ph):
    """Phase 1.6's majority vote chunked (``phases_labels.recombine`` before the IDs): a halo
    of ``vote_iterations`` (+1 for the tail protection) voxels.  Returns ``(store, counts)``:
    the voted labels and their histogram (256 bins)."""
    import dask

    from .features import check_depth

    k_used = report.k_used
    tail = bool(params.vote_iterations > 0 and report.bright_tail_voxels
                and params.tail_protect > 0)
    if params.vote_iterations == 0:
        counts = count_labels(src, ph)
        return src, counts
    depth = params.vote_iterations + int(tail)
    check_depth(src.grid, depth, "majority vote")
    parts = run_tasks([dask.delayed(_vote_block, pure=False)(src, out, region, depth, params,
                                                             tail, k_used)
                       for _, region in src.grid.blocks()], ph.tick, ph.cancel)
    per_pass = ordered_sum([np.array(p[0], np.int64) for p in parts]).tolist()
    changes = []
    for n in per_pass:  # memory stops after the first pass that changed nothing
        changes.append(int(n))
        if n == 0:
            break
    report.vote_changes = changes
    if tail:
        report.tail_protected = int(sum(p[1] for p in parts))
    return out, ordered_sum([p[2] for p in parts])


def _count_block(src, region):
    return np.bincount(src.read(region).ravel(), minlength=256)


def count_labels(src: Store, ph=None):
    """Histogram (256 bins) of a uint8 label store."""
    import dask

    return ordered_sum(run_tasks([dask.delayed(_count_block, pure=False)(src, region)
                                  for _, region in src.grid.blocks()]))


def _mrf_model(cnt, S, Q):
    """``mrf._model`` from summed class statistics (means, 1/(2σ²), Σ log σ)."""
    from ..mrf import _VAR_FLOOR

    n = np.maximum(cnt, 1)[:, None]
    mu = S / n
    var = np.maximum(Q / n - mu ** 2, _VAR_FLOOR)
    empty = cnt == 0
    if empty.any():
        var[empty] = var[~empty].max(axis=0) if (~empty).any() else 1.0
    return mu, 0.5 / var, 0.5 * np.log(var).sum(axis=1)


def _stats_block(feats, src, region, k, tail_protect=None, prot_out=None):
    """The block's class statistics (cnt, S, Q) and, with ``tail_protect``, how many of its
    voxels the tail protection keeps (the labels read with the one-voxel halo it needs); those
    voxels are written into ``prot_out`` (1 = protected) for the passes to read."""
    from ..mrf import _class_stats

    X = np.ascontiguousarray(feats.read(region), np.float32)[..., None]
    if tail_protect is None:
        return _class_stats(X, np.ascontiguousarray(src.read(region)), _INVALID, k), 0
    lab, inner = src.read_padded(region, 1)
    keep = _compact_members(lab, k - 1, tail_protect)[inner]
    prot_out.write(region, keep.astype(np.uint8))
    return _class_stats(X, np.ascontiguousarray(lab[inner]), _INVALID, k), \
        int(np.count_nonzero(keep))


#: Rows (a, b) of the class pair ``m`` (global order (0,0), (0,1), (1,0), (1,1)) that one
#: ICM pass must update for the block's core to be exact.  The kernel updates whole rows along
#: axis 2; a pair's two classes differ only in c, so a voxel's neighbours of its own pair lie in
#: its own row, and a later pair reads an earlier one's rows one step away: pair m reaches the
#: core's rows through the 3 - m pairs after it.  The rule is tight (a shorter reach gives
#: other labels: tests/segmentation/test_dask_potts_rows.py).
PAIR_REACH = (3, 2, 1, 0)
#: The labels and features a pass reads around the block, per axis: on axes 0 and 1 the rows
#: a class-pair 0 row 3 away reads (4); along axis 2 a chain of the 8 classes, each moving
#: c by one (7) plus the last read (8).  Was 8 on every axis (+1 for the tail protection,
#: now read from the store the statistics pass wrote).
POTTS_DEPTH = (4, 4, 8)


def icm_pass_rows(X, lab, prot, model, beta, lo, inner) -> None:
    """One ICM pass in place on a padded block whose first voxel is ``lo`` in the volume (its
    parity) and whose core is ``inner``: the class pairs in memory's global order, each on the
    rows within its :data:`PAIR_REACH` of the core."""
    from ..mrf import _icm_classes_rows_locked

    mu, inv2var, logsd = model
    pcs = np.array([(0 - lo[2]) % 2, (1 - lo[2]) % 2])  # global pc 0 then 1, in local parity
    for m, (pa, pb) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
        r = PAIR_REACH[m]
        _icm_classes_rows_locked(X, lab, prot, _INVALID, mu, inv2var, logsd, float(beta),
                                 (pa - lo[0]) % 2, (pb - lo[1]) % 2, pcs,
                                 max(inner[0].start - r, 0), inner[0].stop + r,
                                 max(inner[1].start - r, 0), inner[1].stop + r)


def _mrf_block(feats, prot_store, src, out, region, k, beta, model):
    """One ICM pass (the 8 parity classes, in memory's order and by global parity) on the block
    grown by :data:`POTTS_DEPTH`: exact in the block.  As ``mrf._icm_pass``, the two classes
    (pa, pb, 0), (pa, pb, 1) go row by row in one call, each pair on the rows within its
    :data:`PAIR_REACH` of the core only.  ``prot_store``: the tail protection's voxels (the
    stats pass wrote them), or None."""
    from ..mrf import _class_stats

    depth = POTTS_DEPTH
    lab, inner = src.read_padded(region, depth)
    lab = np.ascontiguousarray(lab, np.uint8)
    X = np.ascontiguousarray(feats.read_padded(region, depth)[0], np.float32)[..., None]
    prot = np.zeros((0, 0, 0), np.bool_)
    if prot_store is not None:  # protected: compact members of the tail cluster, as memory
        prot = np.ascontiguousarray(prot_store.read_padded(region, depth)[0]).view(np.bool_)
    lo = [max(s.start - d, 0) for s, d in zip(region, depth)]
    before = lab[inner].copy()
    icm_pass_rows(X, lab, prot, model, beta, lo, inner)
    core = np.ascontiguousarray(lab[inner])
    out.write(region, core)
    stats = _class_stats(np.ascontiguousarray(X[inner]), core, _INVALID, k)
    return int(np.count_nonzero(core != before)), stats, np.bincount(core.ravel(), minlength=256)


def potts(feats: Store, src: Store, spare: Store, params, report, ph):
    """``spatial_prior="mrf"`` chunked (``mrf.potts_icm`` as ``phases_labels.recombine`` calls
    it): each pass one task per block with a halo of :data:`POTTS_DEPTH`, the Gaussian
    model re-estimated from the blocks' summed statistics; the tail protection's voxels found
    once, in the first statistics pass (as memory finds them once).  Returns ``(store,
    counts)`` like :func:`vote`."""
    import dask

    from .features import check_depth

    k = report.k_used
    tail = bool(params.vote_iterations > 0 and report.bright_tail_voxels
                and params.tail_protect > 0)
    check_depth(src.grid, max(POTTS_DEPTH), "Potts field")
    blocks = [region for _, region in src.grid.blocks()]
    prot = Store(Path(spare.path).with_name("protected.zarr"), src.grid, np.uint8) \
        if tail else None
    parts = run_tasks([dask.delayed(_stats_block, pure=False)(
        feats, src, r, k, params.tail_protect if tail else None, prot) for r in blocks],
        None, ph.cancel)
    model = _mrf_model(*(ordered_sum([p[0][i] for p in parts]) for i in range(3)))
    if tail:
        report.tail_protected = int(sum(p[1] for p in parts))
    # the passes alternate between two stores other than src (the labels before the field)
    outs = [spare, Store(Path(spare.path).with_name("labels_c.zarr"), src.grid, np.uint8)]
    cur, changes = src, []
    for i in range(params.mrf_iterations):
        out = outs[i % 2]
        parts = run_tasks([dask.delayed(_mrf_block, pure=False)(
            feats, prot, cur, out, r, k, params.mrf_beta, model)
            for r in blocks], lambda f, i=i: ph.tick((i + f) / params.mrf_iterations), ph.cancel)
        n = int(sum(p[0] for p in parts))
        changes.append(n)
        model = _mrf_model(*(ordered_sum([p[1][j] for p in parts]) for j in range(3)))
        counts = ordered_sum([p[2] for p in parts])  # the histogram of what ``out`` holds
        cur = out
        if n == 0:
            break
    if prot is not None:
        import shutil

        shutil.rmtree(prot.path, ignore_errors=True)
    report.vote_changes = changes
    return cur, counts
