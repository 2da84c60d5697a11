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
from . import _ccl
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
    for blk, sel in _ccl.runs_by_key(blocks_of):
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
    idx = np.asarray(dense, np.int64)
    a, b = box_pairs(comps.lo[idx], comps.hi[idx], spacing, epsilon_mm)
    return {int(p) for p in np.union1d(idx[a], idx[b])}


#: Candidate pairs examined at once by :func:`box_pairs` (bounds its temporaries: ~100 B each).
_PAIRS_AT_ONCE = 1 << 20


def box_pairs(lo, hi, spacing, epsilon_mm, *, centres: bool = True):
    """Index pairs ``(a, b)`` (arrays, ``a < b``) of the boxes ``lo:hi`` ((n, 3) each, hi
    exclusive) that lie within ``epsilon_mm``: with ``centres`` the gap between the nearest
    voxel centres the two boxes can hold (``split._candidate_pairs``' bound), else the gap
    between their faces (``split._box_gap_mm``) — the same float expression as those, so the
    same pairs.  A sweep along axis 0 (boxes sorted by their start; each is compared only
    with the boxes that start within its reach), in rounds of at most ``_PAIRS_AT_ONCE``
    candidates: no n × n table and no Python loop over pairs."""
    lo = np.asarray(lo, np.int64).reshape(-1, 3)
    hi = np.asarray(hi, np.int64).reshape(-1, 3)
    none = (np.zeros(0, np.int64), np.zeros(0, np.int64))
    n = len(lo)
    if n < 2:
        return none
    sp = np.asarray(spacing, float)
    top = hi - 1 if centres else hi  # the last voxel centre, or the face
    order = np.argsort(lo[:, 0], kind="stable")
    start0 = lo[order, 0]
    # a superset of the reach along axis 0 (one voxel of slack against rounding)
    reach = top[order, 0] + epsilon_mm / sp[0] + 1.0
    end = np.searchsorted(start0, reach, side="right")
    count = np.maximum(end - np.arange(n) - 1, 0)  # later-starting boxes within reach
    out_a, out_b = [], []
    first = 0
    while first < n:
        cum = np.cumsum(count[first:])
        last = first + max(1, int(np.searchsorted(cum, _PAIRS_AT_ONCE, side="right")))
        cnt = count[first:last]
        total = int(cnt.sum())
        if total:
            ii = np.repeat(np.arange(first, last), cnt)
            run_start = np.repeat(np.cumsum(cnt) - cnt, cnt)
            jj = ii + 1 + (np.arange(total) - run_start)
            pa, pb = order[ii], order[jj]
            gap = np.maximum(0, np.maximum(lo[pb] - top[pa], lo[pa] - top[pb])) * sp
            near = np.sqrt(np.square(gap).sum(-1)) <= epsilon_mm
            out_a.append(np.minimum(pa, pb)[near])
            out_b.append(np.maximum(pa, pb)[near])
        first = last
    if not out_a:
        return none
    return np.concatenate(out_a), np.concatenate(out_b)


def group(dense, comps, surf, spacing, epsilon_mm, radius_fraction=None):
    """``split.group_parts_by_voxel_distance`` on the parts ``dense`` (in label order):
    the groups, largest first, equal sizes by their first part (``epsilon_split``'s order);
    ``radius_fraction``: ``epsilon_split``'s relative bound
    (``SegmentParams.split_radius_fraction``).  Only the parts with surfaces in ``surf`` (those
    :func:`near_pairs` found near another) go to the grouping — which compares its parts'
    boxes pairwise, n × n —; every other part is a group of its own, as it would be there."""
    rank = {p: i for i, p in enumerate(dense)}
    near = [p for p in dense if p in surf]
    boxes = {p: _box(comps, p) for p in near}
    pts = {p: surf[p] for p in near}
    reach = None if radius_fraction is None else _split.reach_of_parts(
        {p: int(comps.size[p]) for p in near}, spacing, radius_fraction)
    groups = _split.group_parts_by_voxel_distance(pts, boxes, spacing, epsilon_mm, reach) \
        if near else []
    groups += [[p] for p in dense if p not in surf]
    return sorted(groups, key=lambda g: (-sum(int(comps.size[p]) for p in g),
                                         min(rank[p] for p in g)))
