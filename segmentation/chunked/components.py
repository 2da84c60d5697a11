"""The epsilon split (1.6) and the object table (2.1), chunked.

The split needs each ID's connected components over the whole volume (26-connectivity), their
sizes and bounding boxes.  Each block labels the components of all its IDs in one union–find
pass (:func:`._ccl.label_ids`: the components ``scipy.ndimage.label`` gives per ID, as
``split.epsilon_split`` finds them, with their sizes, boxes and first voxels) into a scratch
store of local numbers; a component's global number is ``block number × stride + local
number``.  Components that meet across a block face are joined by comparing the two voxel
planes on either side of every block boundary, over the whole cross-section, at the 9 offsets
26-connectivity allows (so blocks that touch only along an edge or at a corner are joined too;
:func:`._ccl.plane_pairs`).  The client merges those equivalences (a sparse graph's connected
components), sums sizes and joins bounding boxes, and then groups the dense components exactly
as ``epsilon_split`` does — the same rule, order and new IDs.  Components inside one block that
are smaller than ``split_min_voxels`` can neither be dense nor meet another block, so only
their count is kept: the table stays small.  This is our own merge of face equivalences rather
than dask-image's ``ndmeasure.label``, whose global equivalence graph runs out of memory near
2500³ (dask-image#391) and which knows nothing of the split's rule.

The inner background (``necks.inner_background``: parts of the background cluster that reach
at most one face of the volume) uses the same machinery with 6-connectivity; a component's
faces follow from its bounding box.

The final pass writes the object IDs and measures them per block
(``_kernels.object_stats``); the client adds the blocks' counts and sums.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _kernels
from ..errors import SegmentationError
from ..objects import ObjectInfo
from . import _ccl, surfaces
from ._blocks import Store, ordered_sum, run_tasks



@dataclass
class Components:
    """The merged components of :func:`split`: ``table`` rows (per-block components kept:
    global number, ID, size, lo(3), hi(3), first flat index), ``root`` (each row's merged
    component) and per merged component ``size``, ``lo``, ``hi`` (bounding box), ``first``
    (flat index of its first voxel), ``cluster`` (its ID before the split), ``new_id`` (its
    ID after the split, 0 = unchanged)."""

    table: np.ndarray
    root: np.ndarray
    size: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    first: np.ndarray
    cluster: np.ndarray
    new_id: np.ndarray

    def ids(self) -> np.ndarray:
        """Each merged component's ID after the split."""
        return np.where(self.new_id > 0, self.new_id, self.cluster)


def _stride(grid) -> int:
    return int(np.prod(grid.chunks)) + 1


_OFFSETS_26 = [(d1, d2) for d1 in (-1, 0, 1) for d2 in (-1, 0, 1)]


def _components_block(voted, local_store, ijk, region, id_of, min_voxels, interior_faces,
                      connectivity=26):
    """Label the block's components of every ID (one pass, :func:`._ccl.label_ids`); store
    the local numbers; return the table rows of the components worth keeping: (local, id,
    size, lo(3), hi(3), first flat index)."""
    ids = id_of[voted.read(region)]
    local, cid, sizes, lo, hi, first_local = _ccl.label_ids(ids, connectivity)
    local_store.write(region, local)
    offset = np.array([s.start for s in region], np.int64)
    shape = np.array(local.shape)
    lo_open = np.array([f[0] for f in interior_faces])  # a low face shared with a block
    hi_open = np.array([f[1] for f in interior_faces])
    touches = ((lo == 0) & lo_open).any(1) | ((hi == shape) & hi_open).any(1)
    keep = (sizes >= min_voxels) | touches
    first_xyz = np.stack(np.unravel_index(first_local[keep], local.shape), 1) + offset
    first = np.ravel_multi_index(tuple(first_xyz.T), voted.grid.shape) if len(first_xyz) \
        else np.zeros(0, np.int64)
    number = np.flatnonzero(keep).astype(np.int64) + 1
    return np.column_stack([number, cid[keep], sizes[keep], lo[keep] + offset,
                            hi[keep] + offset, first]).astype(np.int64)


def _face_pairs(local_store: Store, axis, p, offsets=_OFFSETS_26):
    """Pairs of global component numbers adjacent across the plane between ``p-1`` and ``p``
    along ``axis``: at the in-plane ``offsets`` (all 9 for 26-connectivity, (0, 0) for 6)."""
    grid = local_store.grid
    region = [slice(0, n) for n in grid.shape]
    region[axis] = slice(p - 1, p + 1)
    slab = np.moveaxis(local_store.read(tuple(region)), axis, 0)
    stride = _stride(grid)
    # a block's global number offset: its C-order index (these strides) × the stride
    per_block = np.array([grid.counts[1] * grid.counts[2], grid.counts[2], 1], np.int64) * stride
    b, c = [x for x in range(3) if x != axis]
    row = np.arange(grid.shape[b], dtype=np.int64) // grid.chunks[b] * per_block[b]
    col = np.arange(grid.shape[c], dtype=np.int64) // grid.chunks[c] * per_block[c]
    i = p // grid.chunks[axis]
    return _ccl.plane_pairs(slab[0], slab[1], (i - 1) * per_block[axis], i * per_block[axis],
                            row, col, offsets)


def _groups(dense, lo, hi, sizes, spacing, epsilon_mm):
    """``epsilon_split``'s grouping of one cluster's dense components (given in label order)
    by the box rule: union when the bounding-box gap is within epsilon; groups largest
    first (ties: the group met first in label order)."""
    root = {i: i for i in dense}

    def find(i):
        while root[i] != i:
            root[i] = root[root[i]]
            i = root[i]
        return i

    idx = np.asarray(dense, np.int64)
    for a, b in zip(*surfaces.box_pairs(lo[idx], hi[idx], spacing, epsilon_mm,
                                        centres=False)):
        root[find(int(idx[a]))] = find(int(idx[b]))
    groups = {}
    for i in dense:
        groups.setdefault(find(i), []).append(i)
    return sorted(groups.values(), key=lambda g: -sum(sizes[i] for i in g))


def _merged_components(voted, local_store, id_of, min_voxels, connectivity, offsets, ph):
    """Components of the IDs ``id_of`` gives the voted labels, over all blocks: ``(table,
    root, (size, lo, hi, first, id) per merged component)``; ``table`` rows are the
    per-block components kept (global number first), ``root`` their merged component."""
    import dask
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    grid = voted.grid
    tasks = []
    for ijk, region in grid.blocks():
        interior = [(ijk[a] > 0, ijk[a] < grid.counts[a] - 1) for a in range(3)]
        tasks.append(dask.delayed(_components_block, pure=False)(
            voted, local_store, ijk, region, id_of, min_voxels, interior, connectivity))
    rows_per_block = run_tasks(tasks, lambda f: ph.tick(0.6 * f), ph.cancel)
    stride = _stride(grid)
    table = np.concatenate([np.column_stack([np.full(len(r), grid.index(ijk), np.int64) * stride
                                             + r[:, 0], r[:, 1:]])
                            for (ijk, _), r in zip(grid.blocks(), rows_per_block)])
    pair_tasks = [dask.delayed(_face_pairs, pure=False)(local_store, a, i * grid.chunks[a],
                                                       offsets)
                  for a in range(3) for i in range(1, grid.counts[a])]
    pairs = run_tasks(pair_tasks, lambda f: ph.tick(0.6 + 0.3 * f), ph.cancel)
    pairs = np.concatenate(pairs) if pairs else np.zeros((0, 2), np.int64)
    table = table[np.argsort(table[:, 0])]
    n = len(table)
    if len(pairs):
        a = np.searchsorted(table[:, 0], pairs[:, 0])
        b = np.searchsorted(table[:, 0], pairs[:, 1])
        same = table[a, 1] == table[b, 1]
        a, b = a[same], b[same]
    else:
        a = b = np.zeros(0, np.int64)
    graph = coo_matrix((np.ones(len(a), np.int8), (a, b)), shape=(n, n))
    n_roots, root = connected_components(graph, directed=False)
    size = np.bincount(root, weights=table[:, 2], minlength=n_roots).astype(np.int64)
    lo = np.full((n_roots, 3), np.iinfo(np.int64).max, np.int64)
    hi = np.zeros((n_roots, 3), np.int64)
    first = np.full(n_roots, np.iinfo(np.int64).max, np.int64)
    np.minimum.at(lo, root, table[:, 3:6])
    np.maximum.at(hi, root, table[:, 6:9])
    np.minimum.at(first, root, table[:, 9])
    cluster = np.zeros(n_roots, np.int64)
    cluster[root] = table[:, 1]
    return table, root, (size, lo, hi, first, cluster)


def _moves(table, root, new_id, stride):
    """Per block: (local numbers, new values) of the components whose merged component gets
    ``new_id`` > 0."""
    row_new = new_id[root]
    moved = np.flatnonzero(row_new > 0)
    moves = {}
    for blk, idx in _ccl.runs_by_key(table[moved, 0] // stride):
        rows = moved[idx]
        moves[int(blk)] = (table[rows, 0] % stride, row_new[rows])
    return moves


def _inner_block(voted, local_store, region, move, value):
    lab = voted.read(region)
    local = local_store.read(region)
    lut = np.zeros(int(local.max()) + 1, bool)
    lut[move[0]] = True
    inner = lut[local]
    lab[inner] = value
    voted.write(region, lab)
    return int(np.count_nonzero(inner))


def inner_background(voted, local_store, k_used, params, report, ph):
    """``necks.inner_background`` chunked: parts of cluster 0 (6-connected, over all blocks)
    that reach at most one face of the volume and hold ``split_min_voxels`` voxels become
    cluster ``k_used`` in ``voted`` (rewritten in place); returns how many voxels."""
    import dask

    grid = voted.grid
    only_bg = np.zeros(256, np.uint8)
    only_bg[0] = 1
    table, root, (size, lo, hi, _, _) = _merged_components(
        voted, local_store, only_bg, params.split_min_voxels, 6, [(0, 0)], ph)
    faces = (lo == 0).sum(1) + (hi == np.array(grid.shape)).sum(1)
    inner = (faces < 2) & (size >= params.split_min_voxels)
    moves = _moves(table, root, inner.astype(np.int64), _stride(grid))
    counts = run_tasks([dask.delayed(_inner_block, pure=False)(
        voted, local_store, region, moves[grid.index(ijk)], k_used)
        for ijk, region in grid.blocks() if grid.index(ijk) in moves], None, ph.cancel)
    report.inner_background_voxels = int(sum(counts))
    return report.inner_background_voxels


def split(voted, local_store, id_of, id_counts, spacing, params, report, ph, *,
          epsilon: bool = True):
    """The epsilon split over the blocks.  Returns ``(moves, parent, n_ids, components)``:
    ``moves[block]`` = (local numbers, new IDs) of the components that become new objects,
    ``parent[id]`` the ID each object came from, ``n_ids`` the largest ID + 1 (0 included; as
    ``epsilon_split``'s), ``components`` the merged :class:`Components` (the neck split's
    input).  ``epsilon=False`` only finds the components (no split)."""
    grid = voted.grid
    n_clusters = int(np.flatnonzero(id_counts)[-1]) + 1 if id_counts.any() else 1
    parent = list(range(n_clusters))
    table, root, (size, lo, hi, first, cluster) = _merged_components(
        voted, local_store, id_of, params.split_min_voxels, 26, _OFFSETS_26, ph)
    n_roots = len(size)
    stride = _stride(grid)
    new_id = np.zeros(n_roots, np.int64)
    comps = Components(table, root, size, lo, hi, first, cluster, new_id)
    created = 0
    dense_of = {}
    for c in range(1, n_clusters if epsilon else 1):
        mine = np.flatnonzero(cluster == c)
        if len(mine) < 2 or id_counts[c] == 0:
            continue
        total = int(id_counts[c])
        dense = mine[(size[mine] >= params.split_min_voxels)
                     & (size[mine] >= params.split_min_fraction * total)]
        if len(dense) >= 2:
            dense_of[c] = [int(i) for i in dense[np.argsort(first[dense], kind="stable")]]
    rule = surfaces.distance_rule(params)
    surf = {}
    if rule == "voxels" and dense_of:
        wanted = set()
        for dense in dense_of.values():
            wanted |= surfaces.near_pairs(dense, comps, spacing, params.epsilon_mm)
        if wanted:
            surf = surfaces.surfaces(voted, local_store, id_of, comps, wanted, spacing, ph,
                                     stride=stride)
    for c, dense in dense_of.items():
        if rule == "voxels":
            ordered = surfaces.group(dense, comps, surf, spacing, params.epsilon_mm,
                                     getattr(params, "split_radius_fraction", None))
        else:
            ordered = _groups(dense, lo, hi, size, spacing, params.epsilon_mm)
        if len(ordered) < 2:
            continue
        for g in ordered[1:]:
            if n_clusters + created > 65535:
                raise SegmentationError("epsilon_split: more than 65535 objects; raise "
                                        "epsilon_mm or split_min_voxels")
            new_id[g] = n_clusters + created
            parent.append(c)
            created += 1
    if epsilon:
        report.split_created = created
    moves = _moves(table, root, new_id, stride)
    return moves, parent, n_clusters + created, comps


def _final_block(voted, local_store, out, ijk, region, id_of, move, raw, n_ids, cuts=()):
    ids = id_of[voted.read(region)]
    lab = ids.astype(out.dtype)
    if move is not None:
        local = local_store.read(region)
        lut = np.zeros(int(local.max()) + 1, out.dtype)
        lut[move[0]] = move[1]
        moved = lut[local]
        lab = np.where(moved > 0, moved, lab)
    for store, part, sub, lut in cuts:  # the neck split's new pieces (chunked.necks)
        new = lut.astype(out.dtype)[store.read(part)]
        lab[sub] = np.where(new > 0, new, lab[sub])
    out.write(region, lab)
    cnt, csum, isum, lo, hi = _kernels.object_stats(
        np.ascontiguousarray(lab), np.ascontiguousarray(np.asarray(raw), np.float32), n_ids)
    offset = np.array([s.start for s in region], np.int64)
    csum = csum + cnt[:, None] * offset
    present = cnt > 0
    lo = np.where(present[:, None], lo + offset, np.iinfo(np.int64).max)
    hi = np.where(present[:, None], hi + offset, -1)
    return cnt, csum, isum, lo, hi


def final_labels(voted, local_store, out: Store, image, id_of, moves, n_ids, cluster_of,
                 spacing, ph, necks=None):
    """Write the object IDs into ``out`` and return the object table (``object_table``'s rows);
    ``necks``: the neck split's :class:`~.necks.NeckResult`, or None."""
    import dask

    raw_blocks = image.to_delayed()
    grid = voted.grid
    parts = run_tasks([dask.delayed(_final_block, pure=False)(
        voted, local_store, out, ijk, region, id_of, moves.get(grid.index(ijk)),
        raw_blocks[ijk], n_ids, () if necks is None else necks.entries(grid, ijk, region))
        for ijk, region in grid.blocks()], ph.tick, ph.cancel)
    cnt = ordered_sum([p[0] for p in parts])
    csum = ordered_sum([p[1] for p in parts])
    isum = ordered_sum([p[2] for p in parts])
    lo = np.min(np.stack([p[3] for p in parts]), axis=0)
    hi = np.max(np.stack([p[4] for p in parts]), axis=0)
    voxel_ml = float(np.prod(spacing)) / 1000.0
    objects = []
    for i in range(1, n_ids):
        n = int(cnt[i])
        if n == 0:
            continue
        objects.append(ObjectInfo(
            id=i, voxel_count=n, volume_ml=n * voxel_ml,
            bbox=(tuple(int(v) for v in lo[i]), tuple(int(v) + 1 for v in hi[i])),
            centroid=tuple(float(v) / n for v in csum[i]), mean_intensity=float(isum[i]) / n,
            cluster=int(cluster_of[i])))
    return objects
