"""Brick occupancy for exact ID-based space skipping (pure numpy, no GL).

The volume is cut into bricks of ``B³`` voxels (16³ by default).  For every brick we keep the set
of compact IDs its sampling *footprint* can see: the brick's voxels dilated by one voxel on every
side, because a trilinear/ID-trilinear sample anywhere in the brick reads the 8 corners of its
cell, and those reach one voxel past the brick's upper faces (the lower side is included too, so
clamp-to-edge rounding can never escape the set).  The sets are stored sparsely as sorted
``(brick, id)`` pairs — a few per brick in practice — so 65,535 IDs cost nothing extra.

When focus or alpha changes, :meth:`BrickOccupancy.codes` turns the pairs into one code per
brick in a few milliseconds; that small array is all that goes to the GPU.  The code says whether
the brick holds a visible object at all (else it is skipped), whether it holds an out-of-focus
object (else the shader can skip the focus look-ups), and which single ID it holds if it holds
only one (then no sample in it needs to read the ID texture: all rules agree on a uniform cell).  A sample in a brick whose flag is 0 can only see unfocused IDs, which the shader treats as
anonymous, so jumping over the brick changes nothing in the picture: skipping is exact.

Brick index of a continuous voxel coordinate ``p`` (voxel centres at integers) is
``floor(clamp(p, 0, n - 1) / B)`` per axis — the shader uses the same rule.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from tagcast.errors import TagcastError
from tagcast.model import layout
from tagcast.model.layout import memory_order, slow_axis

DEFAULT_BRICK = 16
_DENSE_LIMIT = 1 << 26  # n_bricks * n_ids up to this: a dense bool table marked by numba; else np.unique


def brick_grid(shape, brick: int = DEFAULT_BRICK) -> tuple[int, int, int]:
    """Number of bricks per axis for a volume ``shape`` (ceil division)."""
    return tuple(-(-int(n) // brick) for n in shape)  # type: ignore[return-value]


def _axis_options(lo_vox: int, hi_vox: int, b0: int, b1: int, brick: int):
    """For voxels [lo_vox, hi_vox) of one axis: (voxel slice, brick index per voxel) options.

    Each voxel belongs to its own brick and, when it sits on a brick's first or last layer, also
    to the neighbouring brick (the one-voxel dilation).  Only bricks in [b0, b1) are kept.
    """
    x = np.arange(lo_vox, hi_vox)
    own = x // brick
    opts = []
    for extra in (0, +1, -1):
        if extra == 0:
            sel = np.ones(len(x), bool)
        elif extra == +1:
            sel = (x % brick) == brick - 1   # last layer of a brick → also the next brick's footprint
        else:
            sel = (x % brick) == 0           # first layer → also the previous brick's footprint
        b = own + extra
        sel &= (b >= b0) & (b < b1)
        if sel.any():
            idx = np.nonzero(sel)[0]
            opts.append((idx, b[idx]))
    return opts


@njit(cache=True, parallel=True)
def _mark_dense(ids, brick, lo, hi, n_ids, table):
    """table[box_flat * n_ids + id] = True for every voxel in the footprint of each brick in
    [lo, hi) (``box_flat``: the brick's C-order index within that box, so the table is the
    box's size, not the volume's).  Brick by brick over its footprint [bB − 1, (b + 1)B] (no
    per-voxel divisions; each voxel is read ~(B + 2)³/B³ times): 3× faster than voxel by voxel."""
    nx, ny, nz = ids.shape
    gy, gz = hi[1] - lo[1], hi[2] - lo[2]
    for bx in prange(lo[0], hi[0]):
        i0 = max(bx * brick - 1, 0)
        i1 = min((bx + 1) * brick + 1, nx)
        for by in range(lo[1], hi[1]):
            j0 = max(by * brick - 1, 0)
            j1 = min((by + 1) * brick + 1, ny)
            for bz in range(lo[2], hi[2]):
                k0 = max(bz * brick - 1, 0)
                k1 = min((bz + 1) * brick + 1, nz)
                base = (((bx - lo[0]) * gy + (by - lo[1])) * gz + (bz - lo[2])) * n_ids
                for i in range(i0, i1):
                    for j in range(j0, j1):
                        for k in range(k0, k1):
                            table[base + ids[i, j, k]] = True


def pairs_to_own_axes(bv: np.ndarray, iv: np.ndarray, view_grid, perm, grid, n_ids: int):
    """Sorted ``(brick, id)`` pairs of the volume's own brick ``grid`` from pairs ``(bv, iv)``
    of the bricks of its axis-permuted view (view axis k = the volume's axis ``perm[k]``, brick
    grid ``view_grid``): the footprint rule treats the axes alike, so only indices move."""
    if tuple(perm) == (0, 1, 2):
        return np.asarray(bv, np.int64), np.asarray(iv, np.int64)
    per_view = np.unravel_index(bv, view_grid)
    own = [None] * 3
    for k, a in enumerate(perm):
        own[a] = per_view[k]
    keys = np.sort(np.ravel_multi_index(tuple(own), grid).astype(np.int64) * n_ids + iv)
    return keys // n_ids, keys % n_ids


def footprint_pairs(ids: np.ndarray, brick: int = DEFAULT_BRICK, bricks_lo=(0, 0, 0), bricks_hi=None,
                    n_ids: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Sorted unique ``(brick_flat_index, id)`` pairs for bricks in the box [bricks_lo, bricks_hi).

    ``brick_flat_index`` is the C-order index into :func:`brick_grid` (x slowest).  Only voxels
    that can reach those bricks are read, so a region update costs a region's worth of work.
    """
    ids = np.asarray(ids)
    if ids.ndim != 3:
        raise TagcastError(f"brick occupancy needs a 3D ID array, got shape {ids.shape}")
    grid = brick_grid(ids.shape, brick)
    hi = grid if bricks_hi is None else tuple(bricks_hi)
    lo = tuple(bricks_lo)
    n_ids = int(ids.max()) + 1 if n_ids is None and ids.size else int(n_ids or 1)
    view, perm = memory_order(ids)
    if perm != (0, 1, 2):
        # another memory order (a memory-mapped NIfTI is Fortran-ordered, a file stored with its
        # axes permuted is anything): the footprint rule treats the axes alike, so work on the
        # view whose axes run slowest-first (no copy) and map its brick indices back
        bv, iv = footprint_pairs(view, brick, [lo[a] for a in perm], [hi[a] for a in perm], n_ids)
        return pairs_to_own_axes(bv, iv, [grid[a] for a in perm], perm, grid, n_ids)
    per_axis = []
    for a in range(3):
        v0 = max(lo[a] * brick - 1, 0)
        v1 = min(hi[a] * brick + 1, ids.shape[a])
        per_axis.append((v0, _axis_options(v0, v1, lo[a], hi[a], brick)))
    box = [max(h - l, 0) for l, h in zip(lo, hi)]
    n_box = box[0] * box[1] * box[2]
    if n_box * n_ids <= _DENSE_LIMIT:  # the common case: a dense presence table, marked by numba
        table = np.zeros(n_box * n_ids, np.bool_)
        # numba reads the array on its own strides (negative ones of a flipped file map too)
        _mark_dense(ids, brick, np.array(lo, np.int64), np.array(hi, np.int64), n_ids, table)
        keys = np.nonzero(table)[0]
        rel = np.unravel_index(keys // n_ids, box)
        bricks = np.ravel_multi_index(tuple(r + l for r, l in zip(rel, lo)), grid).astype(np.int64)
        return bricks, (keys % n_ids).astype(np.int64)
    keys_list = []  # many IDs: sparse keys per block, merged with np.unique
    (x0, ox), (y0, oy), (z0, oz) = per_axis
    for ix, bx in ox:
        sub_x = ids[x0 + ix]
        for iy, by in oy:
            sub_xy = sub_x[:, y0 + iy]
            bxy = (bx[:, None] * grid[1] + by[None, :]) * grid[2]
            for iz, bz in oz:
                block = sub_xy[:, :, z0 + iz]
                bidx = bxy[:, :, None] + bz[None, None, :]
                keys_list.append(np.unique(bidx.astype(np.int64) * n_ids + block))
    keys = np.unique(np.concatenate(keys_list)) if keys_list else np.zeros(0, np.int64)
    return (keys // n_ids).astype(np.int64), (keys % n_ids).astype(np.int64)


@njit(cache=True, parallel=True)
def _ranges(data, lo, scale, brick, grid, out, x_off, nx_all, bx0):
    """Ranges of bricks bx0 .. bx0 + out.shape[0] along axis 0; ``data`` holds global voxels
    x_off .. x_off + data.shape[0] of an axis that has ``nx_all`` voxels."""
    _, ny, nz = data.shape
    for bo in prange(out.shape[0]):
        bx = bx0 + bo
        for by in range(grid[1]):
            for bz in range(grid[2]):
                mn = np.inf
                mx = -np.inf
                for i in range(max(bx * brick - 1, 0), min((bx + 1) * brick + 1, nx_all)):
                    for j in range(max(by * brick - 1, 0), min((by + 1) * brick + 1, ny)):
                        for k in range(max(bz * brick - 1, 0), min((bz + 1) * brick + 1, nz)):
                            v = data[i - x_off, j, k]
                            if v < mn:
                                mn = v
                            if v > mx:
                                mx = v
                out[bo, by, bz, 0] = (mn - lo) * scale
                out[bo, by, bz, 1] = (mx - lo) * scale


def intensity_ranges(data: np.ndarray, lo: float, hi: float, brick: int = DEFAULT_BRICK) -> np.ndarray:
    """(bx, by, bz, 2) float32 (min, max) of the data over each brick's footprint, mapped to [0, 1]
    by ``(v - lo) / (hi - lo)`` as the intensity texture is.  Trilinear samples in a brick lie in
    that range, so a transfer function that is transparent over it makes the brick skippable.

    A memory-mapped volume is read a slab of bricks at a time and its pages released after each.
    """
    from tagcast.model.volume import file_mapping, release_pages

    data = np.asarray(data)
    view, perm = memory_order(data)
    if perm != (0, 1, 2):  # see footprint_pairs: the view's axes run slowest-first, no copy
        return intensity_ranges(view, lo, hi, brick).transpose(tuple(np.argsort(perm)) + (3,))
    grid = brick_grid(data.shape, brick)
    out = np.empty(tuple(grid) + (2,), np.float32)
    span = (hi - lo) if hi > lo else 1.0
    nx = data.shape[0]
    per_slab = grid[0]
    if file_mapping(data) is not None:
        per_slab = max(1, layout.SLAB_VOXELS // max(1, data[0].size) // brick)
    for b0 in range(0, grid[0], per_slab):
        b1 = min(b0 + per_slab, grid[0])
        v0, v1 = max(b0 * brick - 1, 0), min(b1 * brick + 1, nx)
        _ranges(data[v0:v1], float(lo), 1.0 / float(span), int(brick), np.array(grid, np.int64),
                out[b0:b1], v0, nx, b0)
        release_pages(data)
    return out


def transfer_visible(ranges: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """(bx, by, bz) bool: the transfer function's ``alpha`` table (n entries over [0, 1], read with
    linear filtering) is non-zero somewhere in the brick's intensity range.

    Conservative by one table entry and 1e-4 on each side (R16 rounding), so never wrongly False.
    """
    a = np.asarray(alpha, np.float64) > 0
    n = len(a)
    lo = np.clip(np.floor((ranges[..., 0] - 1e-4) * (n - 1)).astype(np.int64), 0, n - 1)
    hi = np.clip(np.ceil((ranges[..., 1] + 1e-4) * (n - 1)).astype(np.int64), 0, n - 1)
    cum = np.concatenate([[0], np.cumsum(a)])  # number of non-zero entries in [lo, hi]
    return (cum[hi + 1] - cum[lo]) > 0


#: largest empty-space distance stored in a code (bits 2..31 of an invisible brick's code)
_MAX_DISTANCE = (1 << 29) - 1


@njit(cache=True, parallel=True)
def _distance_codes(codes, dist, out):
    """out = codes where visible (bit 0), else clip(dist, 1, _MAX_DISTANCE) << 2 (flat arrays)."""
    for i in prange(len(codes)):
        c = codes[i]
        if c & 1:
            out[i] = c
        else:
            d = min(max(dist[i], 1), _MAX_DISTANCE)
            out[i] = np.uint32(d) << np.uint32(2)


@njit(cache=True)
def _chessboard_distance(feature):
    """(X, Y, Z) int32 chessboard distance of every cell to the nearest True cell of
    ``feature`` (0 on those; at least one must be True): the two-pass chamfer with all 26
    neighbours at distance 1 (Rosenfeld & Pfaltz 1966), exact for this metric — a forward raster
    pass over the 13 neighbours already visited, then a backward pass over the other 13."""
    nx, ny, nz = feature.shape
    far = np.int32(nx + ny + nz)
    d = np.empty((nx, ny, nz), np.int32)
    for i in range(nx):
        for j in range(ny):
            for k in range(nz):
                d[i, j, k] = 0 if feature[i, j, k] else far
    for sweep in range(2):
        s = 1 if sweep == 0 else -1
        for i0 in range(nx):
            i = i0 if s == 1 else nx - 1 - i0
            for j0 in range(ny):
                j = j0 if s == 1 else ny - 1 - j0
                for k0 in range(nz):
                    k = k0 if s == 1 else nz - 1 - k0
                    best = d[i, j, k]
                    if best == 0:
                        continue
                    # the neighbours before (i, j, k) in this sweep's raster order
                    for a in range(-1, 2):
                        for b in range(-1, 2):
                            for c in range(-1, 2):
                                if a * 9 + b * 3 + c >= 0:
                                    continue
                                ii, jj, kk = i + s * a, j + s * b, k + s * c
                                if 0 <= ii < nx and 0 <= jj < ny and 0 <= kk < nz:
                                    v = d[ii, jj, kk] + 1
                                    if v < best:
                                        best = v
                    d[i, j, k] = best
    return d


def with_empty_distance(codes: np.ndarray) -> np.ndarray:
    """Codes for hierarchical skipping: each invisible brick or cell (code 0) gets ``d << 2``,
    where ``d`` ≥ 1 is the chessboard distance, in grid units, to the nearest visible one
    (bit 0 set).

    Every brick closer than ``d`` is then invisible too, so a ray in that brick may jump to the
    exit of the (2d − 1)³-brick box around it instead of to the exit of the brick alone — the
    empty-space analogue of skipping at the coarsest pyramid level that is empty.  Visible codes
    are unchanged, so the pictures are unchanged (skipping stays exact).  A distance transform
    of the grid (:func:`_chessboard_distance`, the two-pass chamfer of scipy's
    ``distance_transform_cdt``, exact for the chessboard metric — in numba, so a render does not
    import scipy.ndimage: 0.14 CPU s and 16 MB of RSS): recomputed with every focus/alpha
    change, no rebuild of the occupancy.
    """
    codes = np.ascontiguousarray(codes, np.uint32)
    visible = (codes & 1) != 0
    if visible.all():
        return codes.copy()
    if not visible.any():
        dist = np.full(codes.shape, max(codes.shape) + 1, np.int32)
    else:
        dist = _chessboard_distance(visible)
    out = np.empty(codes.size, np.uint32)
    _distance_codes(codes.reshape(-1), np.ascontiguousarray(dist).reshape(-1), out)
    return out.reshape(codes.shape)


def _pairs_by_slabs(ids: np.ndarray, brick: int, grid, n_ids: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`footprint_pairs` of a memory-mapped volume, a slab of bricks at a time along its
    slowest memory axis, releasing the file's pages after each slab (so the labels never become
    resident as a whole).  In-memory arrays go in one call."""
    from tagcast.model.volume import file_mapping, release_pages

    if file_mapping(ids) is None:
        return footprint_pairs(ids, brick, n_ids=n_ids)
    axis = slow_axis(ids)
    per_slab = max(1, layout.SLAB_VOXELS // max(1, ids.size // ids.shape[axis]) // brick)
    keys = []
    for b0 in range(0, grid[axis], per_slab):
        lo, hi = [0, 0, 0], list(grid)
        lo[axis], hi[axis] = b0, min(b0 + per_slab, grid[axis])
        b, i = footprint_pairs(ids, brick, lo, hi, n_ids=n_ids)
        keys.append(b * n_ids + i)
        # the slab and the footprints' one-voxel rims (read again here after the last slab's release)
        release_pages(ids, ids[tuple(slice(max(0, s0 * brick - 1), s1 * brick + 1)
                                     for s0, s1 in zip(lo, hi))])
    release_pages(ids)   # once whole: what fault-around mapped beside the slabs
    allk = np.sort(np.concatenate(keys))
    return allk // n_ids, allk % n_ids


class BrickOccupancy:
    """Per-brick ID sets of a label volume, and the per-brick visibility derived from a focus mask.

    >>> ids = np.zeros((32, 16, 16), np.uint8); ids[20:, :, :] = 2
    >>> occ = BrickOccupancy(ids, brick=16)
    >>> occ.visibility(np.array([False, False, True])).ravel().tolist()
    [1, 1]
    >>> occ.visibility(np.array([False, True, False])).ravel().tolist()
    [0, 0]
    """

    def __init__(self, ids: np.ndarray, brick: int = DEFAULT_BRICK, n_ids: int | None = None):
        if brick < 2:
            raise TagcastError(f"brick size must be at least 2, got {brick}")
        self.brick = int(brick)
        self.shape = tuple(ids.shape)
        self.grid = brick_grid(self.shape, self.brick)
        self.n_ids = int(n_ids if n_ids is not None else (int(ids.max()) + 1 if ids.size else 1))
        self.bricks, self.ids = _pairs_by_slabs(ids, self.brick, self.grid, self.n_ids)

    @classmethod
    def from_pairs(cls, shape, brick: int, n_ids: int, bricks: np.ndarray, ids: np.ndarray) -> "BrickOccupancy":
        """The occupancy whose sorted ``(brick, id)`` pairs are known (stored beside a pyramid
        level, :mod:`tagcast.renderer.occupancy_cache`): what ``__init__`` would compute."""
        occ = cls.__new__(cls)
        occ.brick = int(brick)
        occ.shape = tuple(int(v) for v in shape)
        occ.grid = brick_grid(occ.shape, occ.brick)
        occ.n_ids = int(n_ids)
        occ.bricks = np.asarray(bricks, np.int64)
        occ.ids = np.asarray(ids, np.int64)
        return occ

    def update(self, ids: np.ndarray, region: tuple[slice, slice, slice]) -> None:
        """Recompute the sets of every brick whose footprint touches ``region`` (voxel slices)."""
        if tuple(ids.shape) != self.shape:
            raise TagcastError(f"brick occupancy: labels changed shape {self.shape} -> {ids.shape}")
        n_new = int(ids[region].max()) + 1 if ids[region].size else 0
        if n_new > self.n_ids:
            self.n_ids = n_new
        lo, hi = [], []
        for a, s in enumerate(region):
            start, stop, _ = s.indices(self.shape[a])
            # voxel v lies in the footprint of bricks floor((v-1)/B) .. floor((v+1)/B)
            lo.append(max((start - 1) // self.brick, 0))
            hi.append(min((stop - 1 + 1) // self.brick + 1, self.grid[a]))
        b, i = footprint_pairs(ids, self.brick, lo, hi, n_ids=self.n_ids)
        gx, gy, gz = np.unravel_index(self.bricks, self.grid)
        inside = ((gx >= lo[0]) & (gx < hi[0]) & (gy >= lo[1]) & (gy < hi[1])
                  & (gz >= lo[2]) & (gz < hi[2]))
        keys = np.concatenate([self.bricks[~inside] * self.n_ids + self.ids[~inside], b * self.n_ids + i])
        keys = np.unique(keys)
        self.bricks, self.ids = keys // self.n_ids, keys % self.n_ids

    def visibility(self, focus: np.ndarray) -> np.ndarray:
        """(bx, by, bz) uint8: 1 where the brick's footprint holds an ID with ``focus[id]`` true.

        IDs beyond ``len(focus)`` count as unfocused; ``focus[0]`` is ignored (anonymous).
        """
        f = np.zeros(max(self.n_ids, len(focus)), bool)
        f[:len(focus)] = np.asarray(focus, bool)
        f[0] = False
        vis = np.zeros(self.grid[0] * self.grid[1] * self.grid[2], np.uint8)
        vis[self.bricks[f[self.ids]]] = 1
        return vis.reshape(self.grid)

    def codes(self, focus: np.ndarray, also_visible: np.ndarray | None = None) -> np.ndarray:
        """(bx, by, bz) uint32 per-brick codes for the shader (``u_bricks``).

        0 = invisible (skip).  Otherwise bit 0 = 1, bit 1 = the footprint holds a non-zero ID
        that is out of focus (so corner IDs must go through the focus map), bits 2.. = the single
        ID the footprint holds when it holds exactly one and that one is in focus (every sampling
        rule then returns it without reading the ID texture), else 0.  ``also_visible`` (bool
        per brick) marks bricks visible for another reason — the context transfer function.
        """
        f = np.zeros(max(self.n_ids, len(focus)), bool)
        f[:len(focus)] = np.asarray(focus, bool)
        f[0] = False
        n_bricks = self.grid[0] * self.grid[1] * self.grid[2]
        focused = f[self.ids]
        vis = np.zeros(n_bricks, bool)
        vis[self.bricks[focused]] = True
        if also_visible is not None:
            vis |= np.asarray(also_visible, bool).ravel()
        needs = np.zeros(n_bricks, bool)
        needs[self.bricks[(~focused) & (self.ids != 0)]] = True
        count = np.bincount(self.bricks, minlength=n_bricks)
        single = np.zeros(n_bricks, np.uint32)
        one = (count[self.bricks] == 1) & focused
        single[self.bricks[one]] = self.ids[one]
        code = np.where(vis, 1 | (needs.astype(np.uint32) << 1) | (single << 2), 0).astype(np.uint32)
        return code.reshape(self.grid)

    def uniform_bricks(self) -> np.ndarray:
        """(bx, by, bz) bool: the brick's footprint holds exactly one ID (no object boundary)."""
        n_bricks = self.grid[0] * self.grid[1] * self.grid[2]
        return (np.bincount(self.bricks, minlength=n_bricks) == 1).reshape(self.grid)

    def brick_id_set(self, bx: int, by: int, bz: int) -> set[int]:
        """The compact IDs brick (bx, by, bz)'s footprint holds (for tests and debugging)."""
        flat = (bx * self.grid[1] + by) * self.grid[2] + bz
        return set(self.ids[self.bricks == flat].tolist())
