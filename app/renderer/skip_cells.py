"""Fine empty-space skipping cells: exact per-cell ID sets and the per-cell skip codes (no GL).

The 16³ bricks of :mod:`tagcast.renderer.bricks` are too coarse to skip by: a ray takes every
sample inside a visible brick's footprint, so samples per frame were 33× (every object visible)
and 67× (bone only) the samples that land in a visible object.  This module keeps the same
information on a fine grid of ``C³`` voxel *cells* (C = 2 at 256³, a power of two chosen so the
grid stays near 4 M cells; :func:`skip_cell_size`), and the shader walks the per-cell codes with
distance-coded jumps (:func:`tagcast.renderer.bricks.with_empty_distance`): a ray in empty space
leaves the whole empty box of cells around it in one jump and lands within one cell of a visible
surface.

Exact footprint.  The shader takes cell index ``floor(clamp(p, 0, n - 1) / C)`` of a sample at
continuous voxel position ``p``; every sampling rule reads voxels ``floor(q)`` and
``floor(q) + 1`` (clamped) of ``q = clamp(p, 0, n - 1)`` along each axis, and nearest reads
``floor(p + 0.5)`` (clamped), which lies between them.  With C a power of two, ``q / C`` is exact
in floating point, so a cell ``c`` can only ever read voxels ``[c·C, min((c + 1)·C, n - 1)]`` per
axis: the cell plus one layer on its *upper* side (``C + 1`` voxels).  The bricks' extra lower
layer is not needed here, which matters at C = 2 (3 voxels per axis instead of 4).

Sub-cells.  A cell on an object's surface is visible, but usually only part of it is: the code of
a visible cell also carries, in bits 24..31, which of its 8 half-size sub-cells hold an in-focus
ID in their own exact footprints (``C/2 + 1`` voxels per axis), and the shader jumps over an empty
sub-cell without sampling it.  So the visibility resolution is C/2 (one voxel at 256³) while the
grid, its texture (4 bytes per cell) and its distance transform stay at C: on the shared chest CT
(membership, 256², 4 views) samples taken fell from 32.7× / 67.0× the samples inside visible
objects (16³ bricks) to 2.6× / 3.1× (every object / bone only).

Storage.  Most cells hold one ID; ``single`` keeps it per cell (``MULTI`` where the footprint
holds several), and the several-ID cells keep sorted ``(cell · 8 + sub-cell) << 32 | id`` keys
of their sub-cells' IDs (a cell's set is the union of its sub-cells').  A focus or alpha change
turns these into one uint32 code per cell (:meth:`SkipCells.codes`, numba, the encoding of the
brick codes plus the sub-cell bits: bit 0 visible, bit 1 holds an out-of-focus ID, bits 2..17
the single focused ID) without touching the labels; a label edit recomputes only the cells its
region reaches (:meth:`SkipCells.update`).

One pass for both label tables.  With fewer than 64 IDs the several-ID cells' sub-cell sets are
64-bit ID masks from one scan of each cell's footprint (:func:`_sub_masks`), and with ``brick``
the same pass also collects the brick occupancy (:class:`~tagcast.renderer.bricks.BrickOccupancy`):
a brick's footprint is its cells' footprints plus its lower rim planes, so its set is the union of
its cells' masks and of the IDs on those planes (:func:`_brick_masks`) — the labels of a
memory-mapped file are read once for both, not twice (1 GB LAS-C labels: 1.1 CPU s, was 2.7).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from tagcast.errors import TagcastError
from tagcast.model import layout
from tagcast.model.layout import memory_order

#: ``single`` value of a cell whose footprint holds more than one ID
MULTI = np.uint32(0xFFFFFFFF)
#: the automatic cell size keeps the cell grid at about this many cells (update time, texture size)
MAX_CELLS = 1 << 22


def skip_cell_size(shape, brick: int = 16, max_cells: int = MAX_CELLS) -> int:
    """The skipping cell size for a volume ``shape``: the smallest power of two ≥ 2 whose grid
    has at most ``max_cells`` cells, capped by the largest power of two dividing ``brick`` (the
    transfer-function visibility comes per brick and is spread over its cells).

    >>> skip_cell_size((256, 256, 256)), skip_cell_size((512, 512, 512)), skip_cell_size((8, 8, 8), 4)
    (2, 4, 2)
    """
    limit = int(brick) & -int(brick)  # largest power of two dividing brick
    cell = 2
    while cell < limit and np.prod([-(-int(n) // cell) for n in shape], dtype=np.int64) > max_cells:
        cell *= 2
    return max(1, min(cell, limit))


def cell_grid(shape, cell: int) -> tuple[int, int, int]:
    """Cells per axis (ceil division): cell index of voxel coordinate p is floor(p / cell)."""
    return tuple(-(-int(n) // cell) for n in shape)  # type: ignore[return-value]


@njit(cache=True, inline="always")
def _one_id(ids, x0, x1, y0, y1, z0, z1):
    """The ID of voxels [x0, x1] × [y0, y1] × [z0, z1] (inclusive, inside the volume) when they
    all hold one, else MULTI; stops at the first other ID."""
    v0 = ids[x0, y0, z0]
    for i in range(x0, x1 + 1):
        for j in range(y0, y1 + 1):
            for k in range(z0, z1 + 1):
                if ids[i, j, k] != v0:
                    return MULTI
    return np.uint32(v0)


@njit(cache=True)
def _scan_box(ids, x0, x1, y0, y1, z0, z1, scratch):
    """Sorted distinct IDs of voxels [x0, x1] × [y0, y1] × [z0, z1] (inclusive, clamped to the
    volume) into scratch[:n]; returns n (0 for a box beyond the volume)."""
    nx, ny, nz = ids.shape
    x1, y1, z1 = min(x1, nx - 1), min(y1, ny - 1), min(z1, nz - 1)
    if x0 > x1 or y0 > y1 or z0 > z1:
        return 0
    v0 = _one_id(ids, x0, x1, y0, y1, z0, z1)  # the common case first: compares only
    if v0 != MULTI:
        scratch[0] = v0
        return 1
    n = 0
    for i in range(x0, min(x1, nx - 1) + 1):
        for j in range(y0, min(y1, ny - 1) + 1):
            for k in range(z0, min(z1, nz - 1) + 1):
                v = ids[i, j, k]
                pos = n  # insertion into the small sorted list (a few IDs at most in practice)
                found = False
                for q in range(n):
                    if scratch[q] == v:
                        found = True
                        break
                    if scratch[q] > v:
                        pos = q
                        break
                if found:
                    continue
                for q in range(n, pos, -1):
                    scratch[q] = scratch[q - 1]
                scratch[pos] = v
                n += 1
    return n


@njit(cache=True)
def _scan_cell(ids, cell, cx, cy, cz, scratch):
    """Sorted distinct IDs of cell (cx, cy, cz)'s footprint (voxels c·C .. (c + 1)·C per axis)."""
    return _scan_box(ids, cx * cell, (cx + 1) * cell, cy * cell, (cy + 1) * cell,
                     cz * cell, (cz + 1) * cell, scratch)


@njit(cache=True)
def _scan_sub(ids, cell, cx, cy, cz, s, scratch):
    """Sorted distinct IDs of sub-cell s (bit 0: upper half in x, bit 1: y, bit 2: z) of cell
    (cx, cy, cz): the half-size cell's own exact footprint, h = C / 2 voxels plus one upper
    layer.  A 1-voxel cell has no halves: every s gives the cell's footprint."""
    h = cell // 2
    if h == 0:
        return _scan_cell(ids, cell, cx, cy, cz, scratch)
    x0 = cx * cell + (s & 1) * h
    y0 = cy * cell + ((s >> 1) & 1) * h
    z0 = cz * cell + ((s >> 2) & 1) * h
    return _scan_box(ids, x0, x0 + h, y0, y0 + h, z0, z0 + h, scratch)


@njit(cache=True, parallel=True)
def _singles(ids, cell, lo, hi, org, single):
    """single[c - org] = the ID of cell c's footprint, or MULTI where it holds several, for the
    cells c of the box [lo, hi).  A compare-only scan that stops at the first other ID (most
    cells hold one ID; the several-ID ones get their sets from _sub_keys)."""
    nx, ny, nz = ids.shape
    for cx in prange(lo[0], hi[0]):
        i1 = min((cx + 1) * cell, nx - 1)
        for cy in range(lo[1], hi[1]):
            j1 = min((cy + 1) * cell, ny - 1)
            for cz in range(lo[2], hi[2]):
                k1 = min((cz + 1) * cell, nz - 1)
                single[cx - org[0], cy - org[1], cz - org[2]] = _one_id(
                    ids, cx * cell, i1, cy * cell, j1, cz * cell, k1)


@njit(cache=True, parallel=True)
def _sub_keys(ids, cell, grid, flat, offsets, keys, counting):
    """For each multi cell flat[m]: counting → offsets[m + 1] = number of (sub-cell, ID) pairs of
    its 8 sub-cells; else keys[offsets[m]:offsets[m + 1]] = (flat[m] · 8 + s) << 32 | id."""
    size = (cell + 1) ** 3
    n_chunks = 256  # one scratch list per chunk of cells, not per cell
    step = -(-len(flat) // n_chunks)
    for ch in prange(n_chunks):
        scratch = np.empty(size, np.int64)
        for m in range(ch * step, min((ch + 1) * step, len(flat))):
            f = flat[m]
            cz = f % grid[2]
            cy = (f // grid[2]) % grid[1]
            cx = f // (grid[1] * grid[2])
            total = 0
            for s in range(8):
                n = _scan_sub(ids, cell, cx, cy, cz, s, scratch)
                if not counting:
                    for q in range(n):
                        keys[offsets[m] + total + q] = ((f * 8 + s) << 32) | scratch[q]
                total += n
            if counting:
                offsets[m + 1] = total


#: the several-ID cells' sub-cell sets go through 64-bit ID masks when every ID is below this
#: (one scan of each cell's footprint instead of two passes of eight sub-cell scans with sorted
#: insertion; the same keys): the usual few-label case
MASK_IDS = 64


@njit(cache=True, inline="always")
def _halves(o, h):
    """Which halves of a cell's footprint voxel offset ``o`` lies in: bit 0 the lower
    (offsets 0..h), bit 1 the upper (h..2h); a 1-voxel cell (h = 0) has only both."""
    if h == 0:
        return 3
    r = 0
    if o <= h:
        r |= 1
    if o >= h:
        r |= 2
    return r


@njit(cache=True, parallel=True)
def _sub_masks(ids, cell, grid, flat, masks, counts):
    """masks[m, s] = the bit set (bit v: ID v, all IDs < 64) of sub-cell s's exact footprint
    (see :func:`_scan_sub`) of cell flat[m]: one scan of the cell's footprint, each row's lower
    and upper half in z ORed into the sub-cells its x and y halves belong to;
    counts[m + 1] = the number of (sub-cell, ID) pairs (bits) of the cell."""
    nx, ny, nz = ids.shape
    h = cell // 2
    one = np.uint64(1)
    for m in prange(len(flat)):
        f = flat[m]
        cz = f % grid[2]
        cy = (f // grid[2]) % grid[1]
        cx = f // (grid[1] * grid[2])
        x0, y0, z0 = cx * cell, cy * cell, cz * cell
        x1, y1, z1 = min(x0 + cell, nx - 1), min(y0 + cell, ny - 1), min(z0 + cell, nz - 1)
        for q in range(8):
            masks[m, q] = 0
        for i in range(x0, x1 + 1):
            hx = _halves(i - x0, h)
            for j in range(y0, y1 + 1):
                hy = _halves(j - y0, h)
                lo = np.uint64(0)
                hi = np.uint64(0)
                for k in range(z0, z1 + 1):
                    b = one << np.uint64(ids[i, j, k])
                    hz = _halves(k - z0, h)
                    if hz & 1:
                        lo |= b
                    if hz & 2:
                        hi |= b
                for sx in range(2):
                    if (hx >> sx) & 1:
                        for sy in range(2):
                            if (hy >> sy) & 1:
                                masks[m, sx | (sy << 1)] |= lo
                                masks[m, sx | (sy << 1) | 4] |= hi
        n = 0
        for q in range(8):
            mk = masks[m, q]
            while mk:
                mk &= mk - one
                n += 1
        counts[m + 1] = n


@njit(cache=True)
def _mask_keys(flat, masks, offsets, keys):
    """The several-ID cells' keys from their sub-cell masks, as :func:`_sub_keys` writes them:
    keys[offsets[m]:offsets[m + 1]] = (flat[m] · 8 + s) << 32 | id, s then id ascending."""
    one = np.uint64(1)
    for m in range(len(flat)):   # serial: a few ms of writes, less than waking the threads
        n = offsets[m]
        for s in range(8):
            mk = masks[m, s]
            v = 0
            while mk:
                if mk & one:
                    keys[n] = ((flat[m] * 8 + s) << 32) | v
                    n += 1
                mk >>= one
                v += 1


@njit(cache=True, parallel=True)
def _brick_masks(ids, cell, brick, single, midx, masks, c0, b0, out):
    """out[b − b0, by, bz] = the ID bit set of brick (b, by, bz)'s footprint — voxels
    [bB − 1, (b + 1)B] per axis (clamped), :func:`tagcast.renderer.bricks.footprint_pairs`'
    rule — from the skip cells of this slab (cells c0.. along axis 0): the union of its cells'
    sets (``single``, or the sub-cell ``masks`` of several-ID cell ``midx``), which cover
    [bB, (b + 1)B], and the IDs of its lower rim planes bB − 1, read from ``ids``."""
    nx, ny, nz = ids.shape
    ncx, gcy, gcz = single.shape
    nbx, gby, gbz = out.shape
    r = brick // cell
    one = np.uint64(1)
    for t in prange(nbx * gby):
        bo = t // gby
        by = t % gby
        bx = b0 + bo
        i0, i1 = max(bx * brick - 1, 0), min((bx + 1) * brick, nx - 1)
        j0, j1 = max(by * brick - 1, 0), min((by + 1) * brick, ny - 1)
        for bz in range(gbz):
            k0, k1 = max(bz * brick - 1, 0), min((bz + 1) * brick, nz - 1)
            acc = np.uint64(0)
            for cx in range(bx * r - c0, min((bx + 1) * r - c0, ncx)):
                for cy in range(by * r, min((by + 1) * r, gcy)):
                    for cz in range(bz * r, min((bz + 1) * r, gcz)):
                        s = single[cx, cy, cz]
                        if s != MULTI:
                            acc |= one << np.uint64(s)
                        else:
                            m = midx[cx, cy, cz]
                            for q in range(8):
                                acc |= masks[m, q]
            if bx > 0:
                i = bx * brick - 1
                for j in range(j0, j1 + 1):
                    for k in range(k0, k1 + 1):
                        acc |= one << np.uint64(ids[i, j, k])
            if by > 0:
                j = by * brick - 1
                for i in range(i0, i1 + 1):
                    for k in range(k0, k1 + 1):
                        acc |= one << np.uint64(ids[i, j, k])
            if bz > 0:
                k = bz * brick - 1
                for i in range(i0, i1 + 1):
                    for j in range(j0, j1 + 1):
                        acc |= one << np.uint64(ids[i, j, k])
            out[bo, by, bz] = acc


_ALL_SUBS = np.uint32(0xFF << 24)


@njit(cache=True, parallel=True)
def _single_codes(single, focus, also, out):
    """Codes of the single-ID cells (multi cells get 0 here): focused ID s → 1 | s << 2 with all
    8 sub-cells visible; an unfocused non-zero ID made visible by ``also`` → 1 | 2; ID 0 → 1."""
    nf = len(focus)
    for c in prange(len(single)):
        s = single[c]
        code = np.uint32(0)
        if s != 0xFFFFFFFF:
            if s < nf and focus[s]:
                code = np.uint32(1) | (np.uint32(s) << np.uint32(2)) | _ALL_SUBS
            elif also[c]:
                code = np.uint32(1) | (np.uint32(2) if s != 0 else np.uint32(0)) | _ALL_SUBS
        out[c] = code


@njit(cache=True)
def _multi_codes(keys, focus, also, out):
    """Codes of the several-ID cells from their sorted sub-cell keys: bits 24..31 = the sub-cells
    holding an in-focus ID (all 8 where ``also``), bit 0 if any, bit 1 if a non-zero ID is out
    of focus."""
    nf = len(focus)
    m = 0
    while m < len(keys):
        c = keys[m] >> 35
        mask = np.uint32(0xFF) if also[c] else np.uint32(0)
        needs = False
        while m < len(keys) and keys[m] >> 35 == c:
            sc = keys[m] >> 32
            i = keys[m] & 0xFFFFFFFF
            if i < nf and focus[i]:
                mask |= np.uint32(1) << np.uint32(sc % 8)
            elif i != 0:
                needs = True
            m += 1
        if mask != 0:
            out[c] = np.uint32(1) | (np.uint32(2) if needs else np.uint32(0)) | (mask << np.uint32(24))
        else:
            out[c] = np.uint32(0)


@njit(cache=True)
def _keys_to_own_axes(keys, grid_view, grid_own, perm):
    """In place: keys of cells of a permuted view (view axis k = the volume's axis perm[k]) →
    keys of the volume's own cells; the sub-cell bit of view axis k moves to bit perm[k]."""
    cv = np.empty(3, np.int64)
    own = np.empty(3, np.int64)
    for m in range(len(keys)):
        sub = keys[m] >> 32
        c, sv = sub // 8, sub % 8
        cv[2] = c % grid_view[2]
        cv[1] = (c // grid_view[2]) % grid_view[1]
        cv[0] = c // (grid_view[2] * grid_view[1])
        so = 0
        for k in range(3):
            own[perm[k]] = cv[k]
            so |= ((sv >> k) & 1) << perm[k]
        cell = (own[0] * grid_own[1] + own[1]) * grid_own[2] + own[2]
        keys[m] = ((cell * 8 + so) << 32) | (keys[m] & 0xFFFFFFFF)


class SkipCells:
    """Per-cell ID sets of a label volume (exact sampling footprint), and the skip codes.

    >>> ids = np.zeros((4, 2, 2), np.uint8); ids[3] = 5
    >>> sc = SkipCells(ids, cell=2, n_ids=6)
    >>> sc.cell_id_set(0, 0, 0), sc.cell_id_set(1, 0, 0)   # cell 0 reads voxels 0..2 only
    ({0}, {0, 5})
    >>> (sc.codes(np.array([False] * 5 + [True])).ravel() & 1).tolist()
    [0, 1]
    """

    def __init__(self, ids: np.ndarray, cell: int, n_ids: int | None = None, brick: int | None = None):
        """``brick``: also collect the brick occupancy of ``brick``-voxel bricks in the same
        pass over the labels (:attr:`brick_pairs`; see :meth:`brick_occupancy`) when the cells
        tile the bricks and every ID is below :data:`MASK_IDS`; else :attr:`brick_pairs` is None."""
        ids = np.asarray(ids)
        if ids.ndim != 3:
            raise TagcastError(f"skip cells need a 3D ID array, got shape {ids.shape}")
        if cell < 1 or cell & (cell - 1):
            raise TagcastError(f"the skip cell size must be a power of two, got {cell}")
        self.cell = int(cell)
        self.shape = tuple(ids.shape)
        self.grid = cell_grid(self.shape, self.cell)
        self.n_ids = int(n_ids if n_ids is not None else (int(ids.max()) + 1 if ids.size else 1))
        self.single = np.empty(self.grid, np.uint32)
        self.keys = np.zeros(0, np.int64)
        #: sorted (brick, id) pairs of the brick occupancy (own axes), when asked for and fused
        self.brick_pairs: tuple[np.ndarray, np.ndarray] | None = None
        self._pairs_brick = None
        fuse = (brick is not None and int(brick) >= 2 and int(brick) % self.cell == 0
                and self.n_ids <= MASK_IDS)
        self._scan(ids, (0, 0, 0), self.grid, brick=int(brick) if fuse else None)

    def brick_occupancy(self, brick: int):
        """The :class:`~tagcast.renderer.bricks.BrickOccupancy` of ``brick``-voxel bricks from
        the pairs collected while scanning (equal to one built from the labels), or None."""
        from tagcast.renderer.bricks import BrickOccupancy

        if self.brick_pairs is None or int(brick) != self._pairs_brick:
            return None
        return BrickOccupancy.from_pairs(self.shape, brick, self.n_ids, *self.brick_pairs)

    # ---- building -------------------------------------------------------------------------
    def _scan(self, ids: np.ndarray, lo, hi, brick: int | None = None) -> np.ndarray:
        """(Re)compute the cells of box [lo, hi): ``single`` in place; returns the box's keys
        and stores them (replacing the box's old keys).  ``brick`` (a whole-volume scan only,
        the cells tiling the bricks, IDs below :data:`MASK_IDS`): the brick occupancy's pairs
        too, per slab while its voxels are read (:attr:`brick_pairs`)."""
        from tagcast.model.volume import file_mapping, release_pages

        # scanned on the view whose axes run slowest-in-memory first (a Fortran-ordered NIfTI map
        # is scanned as its transpose, a flipped one on its own negative strides): no copy
        arr, perm = memory_order(np.asarray(ids))
        permuted = perm != (0, 1, 2)
        grid = tuple(self.grid[a] for a in perm)
        lo = tuple(lo[a] for a in perm)
        hi = tuple(hi[a] for a in perm)
        shape = tuple(b - a for a, b in zip(lo, hi))
        single = np.empty(shape, np.uint32)   # the box's cells, relative to lo
        org = np.array(lo, np.int64)
        mapped = file_mapping(arr) is not None
        # a memory-mapped volume is scanned a slab of cells at a time and its pages released
        per_slab = max(1, layout.SLAB_VOXELS // max(1, arr[0].size) // self.cell) if mapped else grid[0]
        by_mask = self.n_ids <= MASK_IDS
        r = 1 if brick is None else brick // self.cell
        per_slab = max(r, per_slab // r * r)       # a brick's cells within one slab
        bricks = []                                # (view brick flat index, id) per slab
        g = np.array(grid, np.int64)
        keys = []
        for c0 in range(lo[0], hi[0], per_slab):
            c1 = min(c0 + per_slab, hi[0])
            box_lo, box_hi = np.array((c0, lo[1], lo[2]), np.int64), np.array((c1, hi[1], hi[2]), np.int64)
            _singles(arr, self.cell, box_lo, box_hi, org, single)
            slab = single[c0 - lo[0]:c1 - lo[0]]
            multi = np.argwhere(slab == MULTI)
            masks = np.zeros((len(multi), 8), np.uint64)
            if len(multi):
                flat = np.ravel_multi_index(tuple((multi + box_lo).T), grid).astype(np.int64)
                offsets = np.zeros(len(flat) + 1, np.int64)
                if by_mask:
                    _sub_masks(arr, self.cell, g, flat, masks, offsets)
                else:
                    _sub_keys(arr, self.cell, g, flat, offsets, offsets[:0], True)
                offsets = np.cumsum(offsets)
                k = np.empty(int(offsets[-1]), np.int64)
                if by_mask:
                    _mask_keys(flat, masks, offsets, k)
                else:
                    _sub_keys(arr, self.cell, g, flat, offsets, k, False)
                keys.append(k)
            if brick is not None:
                bricks.append(self._slab_bricks(arr, brick, slab, multi, masks, c0))
            if mapped:
                release_pages(arr, arr[max(0, c0 * self.cell - 1):c1 * self.cell + 1])   # slab + rims
        if mapped:
            release_pages(arr)   # once whole: what fault-around mapped beside the slabs
        new = np.concatenate(keys) if keys else np.zeros(0, np.int64)
        box = tuple(slice(a, b) for a, b in zip(lo, hi))
        if permuted:  # back to the volume's axes: cell indices and the sub-cell bits both move
            inv = tuple(int(v) for v in np.argsort(perm))
            _keys_to_own_axes(new, np.array(grid, np.int64), np.array(self.grid, np.int64),
                              np.array(perm, np.int64))
            new.sort()
            lo, hi = tuple(lo[inv[a]] for a in range(3)), tuple(hi[inv[a]] for a in range(3))
            self.single[tuple(slice(a, b) for a, b in zip(lo, hi))] = single.transpose(inv)
        else:
            self.single[box] = single
        self._replace_keys(lo, hi, new)
        if brick is not None:
            from tagcast.renderer.bricks import brick_grid, pairs_to_own_axes

            bv = np.concatenate([b for b, _ in bricks])
            iv = np.concatenate([i for _, i in bricks])
            own = brick_grid(self.shape, brick)
            self.brick_pairs = pairs_to_own_axes(bv, iv, [own[a] for a in perm], perm, own, self.n_ids)
            self._pairs_brick = brick
        return new

    def _slab_bricks(self, arr, brick: int, slab, multi, masks, c0: int):
        """(view brick flat index, id) pairs of the bricks over the slab of cells ``slab``
        (cells c0.. along the view's axis 0; ``multi``/``masks`` its several-ID cells)."""
        from tagcast.renderer.bricks import brick_grid

        r = brick // self.cell
        midx = np.full(slab.shape, -1, np.int64)
        if len(multi):
            midx[tuple(multi.T)] = np.arange(len(multi))
        view_grid = brick_grid(arr.shape, brick)
        b0, b1 = c0 // r, -(-(c0 + slab.shape[0]) // r)
        out = np.empty((b1 - b0, view_grid[1], view_grid[2]), np.uint64)
        _brick_masks(arr, self.cell, brick, slab, midx, masks, c0, b0, out)
        bits = (out.reshape(-1)[:, None] >> np.arange(self.n_ids, dtype=np.uint64)) & np.uint64(1)
        rel, ids = np.nonzero(bits)
        return rel.astype(np.int64) + b0 * view_grid[1] * view_grid[2], ids.astype(np.int64)

    def _replace_keys(self, lo, hi, new: np.ndarray) -> None:
        """Replace the keys of the cells in box [lo, hi) by ``new`` (sorted, all in the box).
        Keys are sorted by cell, so each (x, y) row of the box is one contiguous run of keys:
        found by binary search and spliced, no pass over — or sort of — the whole list."""
        if not len(self.keys):
            self.keys = new
            return
        _, gy, gz = self.grid
        cx, cy = np.meshgrid(np.arange(lo[0], hi[0]), np.arange(lo[1], hi[1]), indexing="ij")
        row = (cx.ravel().astype(np.int64) * gy + cy.ravel()) * gz
        start, end = ((row + lo[2]) * 8) << 32, ((row + hi[2]) * 8) << 32
        a, b = np.searchsorted(self.keys, start), np.searchsorted(self.keys, end)
        na, nb = np.searchsorted(new, start), np.searchsorted(new, end)
        pieces, prev = [], 0
        for i in range(len(row)):
            pieces += [self.keys[prev:a[i]], new[na[i]:nb[i]]]
            prev = b[i]
        pieces.append(self.keys[prev:])
        self.keys = np.concatenate(pieces)

    def update(self, ids: np.ndarray, region: tuple[slice, slice, slice]) -> None:
        """Recompute every cell whose footprint touches ``region`` (voxel slices) after an edit."""
        if tuple(ids.shape) != self.shape:
            raise TagcastError(f"skip cells: labels changed shape {self.shape} -> {tuple(ids.shape)}")
        sub = np.asarray(ids[region])
        n_new = int(sub.max()) + 1 if sub.size else 0
        self.n_ids = max(self.n_ids, n_new)
        lo, hi = [], []
        for a, s in enumerate(region):
            start, stop, _ = s.indices(self.shape[a])
            # voxel v lies in the footprint of cells ceil(v / C) - 1 .. floor(v / C)
            lo.append(max(start // self.cell - 1, 0))
            hi.append(min((stop - 1) // self.cell + 1, self.grid[a]))
        self.brick_pairs = None   # the scan's brick pairs are of the labels before the edit
        if all(h > l for l, h in zip(lo, hi)):
            self._scan(ids, lo, hi)

    # ---- per focus / alpha change ------------------------------------------------------------
    def codes(self, focus: np.ndarray, also_visible: np.ndarray | None = None) -> np.ndarray:
        """(cx, cy, cz) uint32 per-cell codes for the shader: 0 = nothing visible (skip); else
        bit 0, bit 1 = an out-of-focus non-zero ID, bits 2..17 = the single focused ID (as
        :meth:`tagcast.renderer.bricks.BrickOccupancy.codes`), bits 24..31 = the sub-cells
        holding a visible ID.

        ``focus`` is a bool per compact ID (``focus[0]`` ignored; IDs beyond it count as
        unfocused); ``also_visible`` (bool per cell) marks cells visible for another reason —
        the context transfer function.
        """
        f = np.zeros(max(self.n_ids, len(focus)), np.bool_)
        f[:len(focus)] = np.asarray(focus, bool)
        f[0] = False
        n = self.single.size
        also = (np.zeros(n, np.bool_) if also_visible is None
                else np.ascontiguousarray(also_visible, np.bool_).reshape(-1))
        out = np.empty(n, np.uint32)
        _single_codes(self.single.reshape(-1), f, also, out)
        _multi_codes(self.keys, f, also, out)
        return out.reshape(self.grid)

    def cell_id_set(self, cx: int, cy: int, cz: int, sub: int | None = None) -> set[int]:
        """The compact IDs cell (cx, cy, cz)'s footprint holds, or its sub-cell ``sub``'s (bit 0
        the upper half in x, bit 1 in y, bit 2 in z), for tests and debugging."""
        s = int(self.single[cx, cy, cz])
        if s != int(MULTI):
            return {s}
        flat = (cx * self.grid[1] + cy) * self.grid[2] + cz
        sc = self.keys >> 32
        pick = (sc // 8 == flat) if sub is None else (sc == flat * 8 + sub)
        return set((self.keys[pick] & 0xFFFFFFFF).tolist())


def visible_codes(visible: np.ndarray) -> np.ndarray:
    """Skip codes of cells visible for a reason other than IDs (the baseline's transfer
    function): 1 with every sub-cell visible where ``visible``, else 0."""
    return np.where(np.asarray(visible, bool), np.uint32(1) | _ALL_SUBS, np.uint32(0)).astype(np.uint32)


def bricks_to_cells(per_brick: np.ndarray, brick: int, cell: int, grid) -> np.ndarray:
    """Spread a per-brick bool (e.g. transfer-function visibility) over the cell ``grid``: cell c
    lies in brick ``c·cell // brick``, whose footprint holds the cell's, so the result stays
    conservative (never False where a sample could be visible)."""
    if brick % cell:
        raise TagcastError(f"skip cells of {cell} voxels do not tile bricks of {brick}")
    r = brick // cell
    out = np.asarray(per_brick, bool)
    for axis in range(3):
        out = np.repeat(out, r, axis=axis)
    return np.ascontiguousarray(out[:grid[0], :grid[1], :grid[2]])
