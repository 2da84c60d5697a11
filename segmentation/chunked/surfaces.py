"""The epsilon split's voxel-distance grouping (``split.group_parts_by_voxel_distance``) on
blocks: the parts' surface voxels gathered from the block tasks.

In memory, two dense parts of a cluster share a group when their nearest voxels are within
epsilon, found on the parts' 6-connected surfaces (the nearest voxels of two disjoint parts
lie on them; any superset of the surface gives the same groups).  Here each block reports,
for the parts the client asks about, their voxels with a 6-neighbour of another ID — the block
is read with a one-voxel halo, so a block face is no surface — plus the voxels on the image
border (memory's erosion counts them too): exactly the 6-surface, or a superset of it.  Only
the parts of clusters with two or more dense parts whose boxes lie within epsilon of another
are asked about, so the client holds the surfaces of the parts that can be joined and no more.
"""

from __future__ import annotations

import inspect

import numpy as np

from .. import split as _split
from ._blocks import run_tasks


def distance_rule(params) -> str:
    """``"voxels"`` or ``"boxes"``: the grouping ``epsilon_split`` applies with the pipeline's
    call (its ``distance`` default, or a ``SegmentParams.split_distance`` field if one is set);
    ``"boxes"`` for a split.py that knows no other."""
    if not hasattr(_split, "group_parts_by_voxel_distance"):
        return "boxes"
    own = getattr(params, "split_distance", None)
    if own is not None:
        return own
    p = inspect.signature(_split.epsilon_split).parameters.get("distance")
    return "boxes" if p is None or p.default is inspect.Parameter.empty else p.default


def _surface_block(voted, local_store, region, id_of, numbers, parts):
    """Flat indices of the 6-surface voxels of the components with local ``numbers`` in this
    block (``parts``: their merged component, same order)."""
    block, inner = voted.read_padded(region, 1)
    # beyond the image border: an ID no voxel has (the border voxels are surface, as in memory)
    pad = [(1 - i.start, 1 - (n - i.stop)) for i, n in zip(inner, block.shape)]
    ids = np.pad(id_of[block].astype(np.int32), pad, constant_values=-1)
    local = local_store.read(region)
    mine = np.isin(local, numbers)
    core = ids[1:-1, 1:-1, 1:-1]
    surface = np.zeros(local.shape, bool)
    for axis in range(3):
        for step in (0, 2):
            sl = [slice(1, -1)] * 3
            sl[axis] = slice(step, ids.shape[axis] - 2 + step)
            surface |= ids[tuple(sl)] != core
    sel = mine & surface
    flat = np.flatnonzero(sel)
    which = local.ravel()[flat]
    xyz = np.stack(np.unravel_index(flat, local.shape), 1) + np.array([s.start for s in region])
    part = np.asarray(parts, np.int64)[np.searchsorted(numbers, which)]
    return part, np.ravel_multi_index(tuple(xyz.T), voted.grid.shape)


def surfaces(voted, local_store, id_of, comps, wanted, spacing, ph, *, stride):
    """``{component: (n, 3) mm coordinates (index × spacing)}`` of the ``wanted`` merged
    components' surface voxels (``stride``: the component store's block stride)."""
    import dask

    grid = voted.grid
    wanted = np.asarray(sorted(wanted), np.int64)
    rows = np.isin(comps.root, wanted)
    blocks_of = comps.table[rows, 0] // stride
    numbers = comps.table[rows, 0] % stride
    owners = comps.root[rows]
    tasks = []
    for blk in np.unique(blocks_of):
        sel = blocks_of == blk
        order = np.argsort(numbers[sel])
        region = grid.region(np.unravel_index(int(blk), grid.counts))
        tasks.append(dask.delayed(_surface_block, pure=False)(
            voted, local_store, region, id_of, numbers[sel][order], owners[sel][order]))
    found = run_tasks(tasks, None, ph.cancel)
    part = np.concatenate([f[0] for f in found]) if found else np.zeros(0, np.int64)
    flat = np.concatenate([f[1] for f in found]) if found else np.zeros(0, np.int64)
    order = np.lexsort((flat, part))
    part, flat = part[order], flat[order]
    sp = np.asarray(spacing, float)
    out = {}
    for c in wanted:
        a, b = np.searchsorted(part, [c, c + 1])
        out[int(c)] = np.stack(np.unravel_index(flat[a:b], grid.shape), 1).astype(float) * sp
    return out


def _box(comps, p):
    return tuple(slice(int(x), int(y)) for x, y in zip(comps.lo[p], comps.hi[p]))


def near_pairs(dense, comps, spacing, epsilon_mm):
    """The parts of ``dense`` that have another part of it whose box is within epsilon
    (voxel centre to voxel centre: a lower bound of their voxels' distance, so no part that
    can be joined is left out): only these can be joined."""
    out = set()
    for ia, a in enumerate(dense):
        for b in dense[ia + 1:]:
            if _centre_gap(comps.lo[a], comps.hi[a], comps.lo[b], comps.hi[b],
                           spacing) <= epsilon_mm:
                out.update((a, b))
    return out


def _centre_gap(lo1, hi1, lo2, hi2, spacing) -> float:
    gap = [max(0, int(a2) - (int(b1) - 1), int(a1) - (int(b2) - 1)) * sp
           for a1, b1, a2, b2, sp in zip(lo1, hi1, lo2, hi2, spacing)]
    return float(np.sqrt(np.sum(np.square(gap))))


def group(dense, comps, surf, spacing, epsilon_mm, radius_fraction=None):
    """``split.group_parts_by_voxel_distance`` on the parts ``dense`` (in label order):
    the groups, largest first, equal sizes by their first part (``epsilon_split``'s order);
    ``radius_fraction``: ``epsilon_split``'s relative bound
    (``SegmentParams.split_radius_fraction``)."""
    rank = {p: i for i, p in enumerate(dense)}
    boxes = {p: _box(comps, p) for p in dense}
    pts = {p: surf.get(p, np.zeros((0, 3))) for p in dense}
    reach = None if radius_fraction is None else _split.reach_of_parts(
        {p: int(comps.size[p]) for p in dense}, spacing, radius_fraction)
    groups = _split.group_parts_by_voxel_distance(pts, boxes, spacing, epsilon_mm, reach)
    return sorted(groups, key=lambda g: (-sum(int(comps.size[p]) for p in g),
                                         min(rank[p] for p in g)))
