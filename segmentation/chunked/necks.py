"""The neck split (``necks.split_necks``, end of phase 1.6), chunked and exact.

``split_necks`` computes a chamfer distance and floods it per object, but nothing in it crosses
from one 26-connected component of an ID to another: the distance propagates only through
voxels of the same ID, and the flood joins only neighbours of the same ID.  Each component can
therefore be cut on its own bounding box, in the same raster order as in memory (a crop keeps
the relative order of its voxels), with one voxel of background added on every side where the
box does not reach the image border (in memory the voxel beyond is of another ID — a
boundary —, while the image border is none).  That is exact, not an approximation.

The components are the epsilon split's (``components._merged_components``; the split moves
whole components, so they are the components of the split's output too).  Components inside
one block are cut by one task per block, on crops of the block; a component that spans blocks
gets a task of its own that reads its bounding box from the component store.  Such a task holds
about :data:`BYTES_PER_VOXEL` bytes per voxel of the box (the distance, the order, the basins;
the flood's union–find is kept per basin, not per voxel); a component whose box exceeds the
task budget is left whole and the report says so (the labels then differ from memory's on
it).  Components smaller than ``split_min_voxels`` are never cut (every basin of theirs is too
small to stand alone).

Each task returns its pieces (the root voxel's flat index in the whole image, the group's, the
size) and writes the piece numbers of components cut in two or more into a piece store; the
client numbers the new objects in ``split_necks``' order (object, group, larger piece first)
and the final pass writes them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import necks as _necks
from . import _ccl
from ._blocks import Grid, Store, run_tasks

#: Bytes a component task holds per voxel of its (padded) box: the box 1, distance 4, the
#: order ≤ 4, the flood's basins 4 (which become the piece numbers; the union–find is per
#: basin, ``necks.flood``), reading ~1.  Measured (peak RSS growth of the task, VmHWM): 9.5 B
#: per box voxel on the 256³ phantom's 10 M-voxel box, 8.3 on the zoomed example CT's 10.6 M
#: (the per-voxel union–find before: 20.1 and 22.0); this budget is the bound with every
#: array full.
BYTES_PER_VOXEL = 14


def _cut(mine, touches_lo, touches_hi, spacing, depth_mm, min_voxels):
    """``split_necks``' distance and flood on one component's crop ``mine`` (bool).

    ``touches_lo/hi[a]``: the crop's side on axis a is the image border (no padding there).
    Returns ``(pieces, roots, groups, sizes)``: ``pieces`` the crop's piece number per voxel
    (1.., 0 outside; None when the component stays whole), the roots and groups as (a, b, c)
    crop coordinates, the piece sizes; pieces are numbered in the roots' raster order.
    """
    lab, inner = _padded(mine.shape, touches_lo, touches_hi)
    lab[inner] = mine
    return _cut_padded(lab, inner, spacing, depth_mm, min_voxels)


def _padded(shape, touches_lo, touches_hi):
    """A zero uint8 array for a crop of ``shape`` with one voxel of background on every side
    that is not the image border, and the crop's place in it."""
    pad = [(0 if lo else 1, 0 if hi else 1) for lo, hi in zip(touches_lo, touches_hi)]
    lab = np.zeros(tuple(int(n) + p[0] + p[1] for n, p in zip(shape, pad)), np.uint8)
    return lab, tuple(slice(p[0], p[0] + int(n)) for p, n in zip(pad, shape))


def _cut_padded(lab, inner, spacing, depth_mm, min_voxels):
    """:func:`_cut` on the padded crop ``lab`` (uint8, 1 = the component; ``lab[inner]`` is
    the crop): the in-memory split's ``necks._chamfer``, ``necks._order`` and
    ``necks.flood`` (its union–find per basin).  Holds ~13 B per voxel of
    ``lab`` at its peak (``lab`` 1, the distance 4, the order ≤ 4, the basins 4, which then
    become the piece numbers) plus 16 B per basin."""
    sp = np.array([float(s) for s in spacing])
    dist = np.empty(lab.shape, np.float32)
    _necks._chamfer(lab, sp, dist)
    order = _necks._order(lab, dist, depth_mm / 8.0)
    basin = np.full(lab.size, -1, np.int32)
    root_voxel, parent, size, group, n = _necks.flood(lab, dist, order, float(depth_mm),
                                                       int(min_voxels), basin)
    del order, dist
    roots, root_flat, grp_flat, sizes = _necks.pieces(root_voxel, parent, size, group, n)
    shift = np.array([s.start for s in inner], np.int64)
    roots_xyz = np.stack(np.unravel_index(root_flat, lab.shape), 1) - shift
    grp_xyz = np.stack(np.unravel_index(grp_flat, lab.shape), 1) - shift
    if len(roots) < 2:
        return None, roots_xyz, grp_xyz, sizes
    new_id = np.zeros(max(n, 1), np.int32)
    new_id[roots] = np.arange(1, len(roots) + 1, dtype=np.int32)  # pieces in root order
    _necks.relabel(basin, parent, new_id)  # the basins become the piece numbers
    return basin.reshape(lab.shape)[inner], roots_xyz, grp_xyz, sizes


def _flat(xyz, offset, shape):
    return np.ravel_multi_index(tuple((np.asarray(xyz, np.int64) + offset).T), shape) \
        if len(xyz) else np.zeros(0, np.int64)


def _rows(comp, xyz_roots, xyz_grp, sizes, offset, shape):
    """One row per piece: (component, root flat, group flat, size, piece number)."""
    k = len(sizes)
    return np.column_stack([np.full(k, comp, np.int64), _flat(xyz_roots, offset, shape),
                            _flat(xyz_grp, offset, shape), sizes,
                            np.arange(1, k + 1, dtype=np.int64)])


def _block_task(local_store: Store, pieces: Store, region, cands, spacing, depth_mm,
                min_voxels):
    """Cut the components that lie inside this block (``cands``: rows of (component, local
    number, lo(3), hi(3)) in block coordinates).  Piece numbers of components cut in two or
    more go to ``pieces`` as ``code`` = running number in the block.  Returns the piece rows
    of the cut components with their codes (component, root, group, size, code)."""
    local = local_store.read(region)
    shape = local_store.grid.shape
    offset = np.array([s.start for s in region], np.int64)
    block_shape = np.array(local.shape)
    out = None
    rows = []
    code = 0
    for comp, number, *box in cands.tolist():  # an int64 array in the graph: 72 B a row
        lo, hi = np.array(box[:3]), np.array(box[3:])
        sub = tuple(slice(a, b) for a, b in zip(lo, hi))
        mine = local[sub] == number
        glo, ghi = lo + offset, hi + offset
        cut, r, g, s = _cut(mine, glo == 0, ghi == np.array(shape), spacing, depth_mm,
                            min_voxels)
        if cut is None:
            continue
        if out is None:
            out = np.zeros(block_shape, np.int32)
        out[sub][cut > 0] = cut[cut > 0] + code
        row = _rows(comp, r, g, s, glo, shape)
        row[:, 4] += code
        code += len(s)
        rows.append(row)
    if out is not None:
        pieces.write(region, out)
    return np.concatenate(rows) if rows else np.zeros((0, 5), np.int64)


def _component_task(local_store: Store, numbers, comp, lo, hi, path, spacing, depth_mm,
                    min_voxels):
    """Cut one component that spans blocks: its box ``lo:hi`` read block by block from the
    component store (``numbers``: its per-block global numbers, sorted).  Writes its piece
    numbers to a store of its own at ``path`` when it is cut; returns its piece rows (piece
    number last)."""
    grid = local_store.grid
    stride = int(np.prod(grid.chunks)) + 1
    lo, hi = np.asarray(lo, np.int64), np.asarray(hi, np.int64)
    numbers = np.asarray(numbers, np.int64)
    lab, inner = _padded(hi - lo, lo == 0, hi == np.array(grid.shape))
    crop = lab[inner]
    first = lo // np.array(grid.chunks)
    last = (hi - 1) // np.array(grid.chunks)
    for ijk in np.ndindex(*(last - first + 1)):
        blk_ijk = tuple(int(v) for v in first + ijk)
        blk = grid.index(blk_ijk)
        mine = numbers[numbers // stride == blk] % stride  # its local numbers in this block
        if not len(mine):
            continue
        region = grid.region(blk_ijk)
        part = tuple(slice(max(s.start, int(a)), min(s.stop, int(b)))
                     for s, a, b in zip(region, lo, hi))
        loc = local_store.read(part)
        lut = np.zeros(max(int(loc.max(initial=0)), int(mine.max())) + 1, np.uint8)
        lut[mine] = 1
        crop[tuple(slice(s.start - int(a), s.stop - int(a)) for s, a in zip(part, lo))] = \
            lut[loc]
        del loc
    cut, r, g, s = _cut_padded(lab, inner, spacing, depth_mm, min_voxels)
    if cut is not None:
        st = Store(path, Grid(tuple(int(v) for v in hi - lo),
                              tuple(min(c, int(n)) for c, n in zip(grid.chunks, hi - lo))),
                   np.int32)
        st.write(tuple(slice(0, int(n)) for n in hi - lo), cut)
    return _rows(comp, r, g, s, lo, grid.shape)


@dataclass
class NeckResult:
    """What the final pass needs: ``pieces`` (the block store of cut in-block components),
    ``block_luts[block]`` (code → new ID, 0 = keeps its ID), ``spanning`` (path, lo, hi, lut)
    of cut components that span blocks."""

    pieces: Store | None = None
    block_luts: dict = field(default_factory=dict)
    spanning: list = field(default_factory=list)
    tasks: int = 0
    stats: dict = field(default_factory=dict)

    def entries(self, grid, ijk, region):
        """``(store, store region, block sub-region, lut)`` to apply to block ``ijk``."""
        out = []
        blk = grid.index(ijk)
        if blk in self.block_luts:
            out.append((self.pieces, region, tuple(slice(0, s.stop - s.start) for s in region),
                        self.block_luts[blk]))
        for path, lo, hi, lut in self.spanning:
            a = [max(s.start, int(x)) for s, x in zip(region, lo)]
            b = [min(s.stop, int(x)) for s, x in zip(region, hi)]
            if all(x < y for x, y in zip(a, b)):
                st = Store(path, Grid(tuple(int(y - x) for x, y in zip(lo, hi)), (1, 1, 1)),
                           np.int32, create=False)
                out.append((st, tuple(slice(x - int(c), y - int(c)) for x, y, c in zip(a, b, lo)),
                            tuple(slice(x - s.start, y - s.start) for x, y, s in zip(a, b, region)),
                            lut))
        return out


def split(local_store: Store, comps, obj_of, n_ids, scratch, spacing, params, report, ph,
          *, budget_bytes):
    """``necks.split_necks`` over the blocks.  ``comps``: the merged components
    (``components.Components``), ``obj_of[component]`` its ID after the epsilon split,
    ``n_ids`` the split's maximum ID + 1.  Returns ``(NeckResult, source, n_ids)``:
    ``source[id]`` the ID each object came from (as ``split_necks``)."""
    import dask

    grid = local_store.grid
    stride = int(np.prod(grid.chunks)) + 1
    table, root = comps.table, comps.root
    min_voxels = int(params.split_min_voxels)
    depth = float(params.neck_depth_mm)
    n_rows = np.bincount(root, minlength=len(comps.size))
    cand = (comps.size >= min_voxels) & (obj_of > 0)
    # in-block components: one task per block; spanning ones: one task each
    row_ok = cand[root] & (n_rows[root] == 1)
    blocks_of = table[:, 0] // stride
    tasks, skipped = [], 0
    pieces = Store(scratch / "necks.zarr", grid, np.int32)
    block_jobs = []
    n_in_block = 0
    ok_rows = np.flatnonzero(row_ok)
    for blk, idx in _ccl.runs_by_key(blocks_of[ok_rows]):
        sel = ok_rows[idx]  # this block's rows, in table order
        ijk = np.unravel_index(int(blk), grid.counts)
        region = grid.region(ijk)
        off = np.array([s.start for s in region], np.int64)
        cands = np.column_stack([root[sel], table[sel, 0] % stride, table[sel, 3:6] - off,
                                 table[sel, 6:9] - off])
        tasks.append(dask.delayed(_block_task, pure=False)(
            local_store, pieces, region, cands.astype(np.int64), spacing, depth, min_voxels))
        n_in_block += len(cands)
        block_jobs.append(int(blk))
    spanning = []
    largest = 0
    order = np.argsort(root, kind="stable")
    starts = np.searchsorted(root[order], np.arange(len(comps.size) + 1))
    for c in np.flatnonzero(cand & (n_rows >= 2)):
        lo, hi = comps.lo[c], comps.hi[c]
        box_voxels = int(np.prod(hi - lo + 2))
        if box_voxels * BYTES_PER_VOXEL > budget_bytes:
            skipped += 1
            continue
        largest = max(largest, box_voxels)
        numbers = np.sort(table[order[starts[c]:starts[c + 1]], 0])
        path = str(scratch / f"necks-{int(c)}.zarr")
        tasks.append(dask.delayed(_component_task, pure=False)(
            local_store, numbers, int(c), lo.tolist(), hi.tolist(), path, spacing, depth,
            min_voxels))
        spanning.append((int(c), path, lo, hi))
    results = run_tasks(tasks, ph.tick, ph.cancel)
    if skipped:
        report.warnings.append(
            f"the neck split left {skipped} component(s) whole: the bounding box of each "
            f"exceeds the task budget ({budget_bytes / 2**20:.0f} MB at {BYTES_PER_VOXEL} B "
            "per voxel); the labels differ from the in-memory engine's there")
    source, res, created = _number(results, block_jobs, spanning, obj_of, n_ids, pieces)
    res.tasks = len(tasks)
    res.stats = {"block_tasks": len(block_jobs), "in_block_components": n_in_block,
                 "spanning_tasks": len(spanning),
                 "largest_box_voxels": largest,
                 "largest_box_bytes": largest * BYTES_PER_VOXEL, "left_whole": skipped}
    report.neck_split_created = created
    return res, source, n_ids + created


def _number(results, block_jobs, spanning, obj_of, n_ids, pieces):
    """New IDs in ``split_necks``' order: pieces sorted by (object, group, -size, root); per
    (object, group) the first keeps the object's ID, the others get the next new IDs."""
    n_block = len(block_jobs)
    rows = [np.column_stack([r, np.full(len(r), t, np.int64)])
            for t, r in enumerate(results) if len(r)]
    res = NeckResult(pieces=pieces)
    source = list(range(n_ids))
    if not rows:
        return source, res, 0
    allr = np.concatenate(rows)  # component, root, group, size, piece/code, task
    obj = obj_of[allr[:, 0]]
    keyed = np.lexsort((allr[:, 1], -allr[:, 3], allr[:, 2], obj))
    new = np.zeros(len(allr), np.int64)
    seen = set()
    for t in keyed:
        key = (int(obj[t]), int(allr[t, 2]))
        if key not in seen or len(source) >= 65535:  # out of IDs: the piece stays with it
            seen.add(key)
        else:
            new[t] = len(source)
            source.append(int(obj[t]))
    rows_of = dict(_ccl.runs_by_key(allr[:, 5]))

    def lut_of(task):
        """Piece number → new ID (0: keeps its ID) for one task's pieces; None if none moves."""
        sel = rows_of.get(task)
        if sel is None or not new[sel].any():
            return None
        lut = np.zeros(int(allr[sel, 4].max()) + 1, np.int64)
        lut[allr[sel, 4]] = new[sel]
        return lut

    for t, blk in enumerate(block_jobs):
        lut = lut_of(t)
        if lut is not None:
            res.block_luts[blk] = lut
    for j, (c, path, lo, hi) in enumerate(spanning):
        lut = lut_of(n_block + j)
        if lut is not None:
            res.spanning.append((path, lo, hi, lut))
    return np.array(source, np.int64), res, len(source) - n_ids
