"""Resolution that follows the zoom: a multiscale OME-Zarr drawn through the brick cache.

Each frame (:meth:`ZoomCache.frame`, on the GL thread before the draw) asks
:func:`~tagcast.renderer.brick_cache.wanted_bricks` which brick of which level every visible part
of the volume needs at the current zoom and viewport (the screen-space voxel footprint), nearest
first; the LRU cache (:class:`~tagcast.renderer.brick_cache.BrickCache`) says which are missing
and which slots may be reused; the missing bricks are read from their stored level (whole file
chunks through :class:`tagcast.io.zarr_io.LevelReader` and a :class:`ChunkCache`), their labels
compacted and their normals built from the level's labels around them — on the GL thread, or with
``threaded`` (the viewer) in one reader thread — and up to ``loads_per_frame`` a frame written
into the atlases
(:class:`~tagcast.renderer.virtual_bricks.VirtualBricks`).  Bricks not resident yet draw from the
finest coarser level that is: the coarsest level is read whole at the start and pinned.  A brick
whose labels are all 0 at some level is empty at every finer level too (the label pyramid keeps
any object over background, :func:`tagcast.model.pyramid.label_priority`), so its finer bricks are
never asked for.

The renderer keeps its whole-volume textures of the coarse level (the viewer's state, picking,
editing); with the cache attached the raymarcher reads the atlases instead, in the level-0 voxel
grid, with space skipping off (the skip cells describe the coarse level only).  Once every wanted
brick is resident at level 0 the picture is the full-resolution render's (tested).  The GPU bytes
of the renderer's textures and the atlases together are checked against the budget every frame
(``over_budget``).

Label values are compacted with the coarse level's table (the renderer's LUT rows); a value found
only at a finer level becomes 0 and is counted in ``unknown_voxels``.  Intensities are normalised
with the coarse level's range (values outside it clamp).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from tagcast.errors import TagcastError
from tagcast.wording import count, noun
from tagcast.renderer.brick_cache import (APRON, BrickGrid, ViewGeometry, atlas_layout, brick_block,
                                          slot_bytes, wanted_bricks, wanted_bricks_bounded)

#: voxels per brick edge (a power of two): 32³ bricks are ~190 KB of atlas each with the apron
DEFAULT_BRICK = 32
#: bricks read and uploaded per frame (count-based: a test counts them, the viewer keeps its pace)
LOADS_PER_FRAME = 8
#: normals need this many voxels of labels beyond the brick's apron (the σ = 1 kernel's radius)
NORMAL_MARGIN = 2


#: the viewer redraws while bricks arrive once they add this share to the bricks last drawn
REDRAW_SHARE = 0.5

#: bytes of decompressed file chunks kept for the brick reads (a brick with its apron touches up
#: to 27 chunks of the file; neighbouring bricks share them)
CHUNK_CACHE_BYTES = 96 << 20


#: on a software rasteriser (llvmpipe: textures are process memory) the atlases leave this share
#: of the budget to the rest of the brick path — the chunk cache, zarr's decompression, the
#: growth copy's old texture.  Measured on the 4 GB OME-Zarr at the default 1 GiB: with the atlases
#: at the whole budget, a full cache held 1503 MB of RSS (1751 MB peak during the last growth);
#: the process beside them takes ~0.58 GB, so 3/4 of the budget keeps a full cache near 1.4 GB
SOFTWARE_RESERVE_SHARE = 0.25


def software_reserve(budget_bytes: int) -> int:
    """Bytes of the budget not given to the atlases on a software rasteriser."""
    return int(SOFTWARE_RESERVE_SHARE * int(budget_bytes))


def _software(ctx) -> bool:
    from tagcast.renderer.budget import is_software_renderer

    return is_software_renderer(ctx)


@dataclass(frozen=True)
class CacheSizing:
    """What sizes a scene's atlases for a budget: the grid, the renderer's own texture bytes, one
    slot's channels, whether the budget is RAM (software rasteriser), the GL 3D-texture limit."""

    grid: BrickGrid
    own_bytes: int
    ids_bytes: int
    normals: bool
    software: bool
    max_3d: int = 2048
    labels: bool = True

    def slots(self, budget_bytes: int) -> int:
        """Cache slots (atlas slots less the all-zero slot 0) a budget of ``budget_bytes`` holds."""
        per = slot_bytes(self.grid.brick, ids_bytes=self.ids_bytes, normals=self.normals)
        page = int(np.prod(self.grid.grid(0))) * (16 + 4)      # as VirtualBricks counts it
        atlas = int(budget_bytes) - self.own_bytes - (software_reserve(budget_bytes) if self.software else 0)
        n = (atlas - page) // per
        if n < 2:
            return 0
        return int(np.prod(atlas_layout(n, self.grid.brick + 2 * APRON, self.max_3d))) - 1

    def budget_mb(self, n_bricks: int) -> float:
        """The smallest ``--gpu-budget`` (MB, in 0.1 steps) whose atlases hold ``n_bricks``."""
        per = slot_bytes(self.grid.brick, ids_bytes=self.ids_bytes, normals=self.normals)
        low = (self.own_bytes + (n_bricks + 1) * per) / (1 - SOFTWARE_RESERVE_SHARE if self.software else 1)
        mb = math.ceil(low / 2**20 * 10) / 10
        for _ in range(10_000):          # the layout keeps ≥ 95 % of the slots: a few steps
            if self.slots(int(mb * 2**20)) >= n_bricks:
                break
            mb = round(mb + 0.1, 1)
        return mb

    def whole_level0_mb(self) -> float:
        """The smallest ``--gpu-budget`` (MB, 0.1 steps) at which ``tagcast view`` draws level 0
        whole, without the brick cache (:func:`tagcast.renderer.refine.plan_refinement`)."""
        from tagcast.model.pyramid import texture_bytes
        from tagcast.renderer.refine import plan_refinement

        shapes = [self.grid.level_shape(L) for L in range(self.grid.n_levels)]
        ids = np.dtype(f"u{self.ids_bytes}") if self.labels else None
        mb = math.ceil(texture_bytes(shapes[0], ids_dtype=ids, normals=self.labels) / 2**20 * 10) / 10
        for _ in range(10_000):
            try:
                if plan_refinement(shapes, int(mb * 2**20), ids_dtype=ids, max_3d=self.max_3d).target == 0:
                    break
            except TagcastError:
                pass
            mb = round(mb + 0.1, 1)
        return mb


class BrickBudgetFull(TagcastError):
    """The budget's atlases cannot hold the coarsest level's bricks (the pinned fallback) and one
    finer brick: the renderer's own coarse textures are drawn instead (``sizing`` for the hint)."""

    def __init__(self, message: str, sizing: CacheSizing, affine):
        super().__init__(message)
        self.sizing, self.affine = sizing, np.asarray(affine, float)


def budget_hint(sizing: CacheSizing, wanted: list, drawn: str) -> str:
    """``budget full: showing level L here; --gpu-budget N would show level M`` — N the budget whose
    atlases hold the coarsest level and every brick of ``wanted`` (the view's unbounded list)."""
    top = sizing.grid.n_levels - 1
    n = sizing.grid.count(top) + sum(1 for k in wanted if k[0] != top)
    finest = min((k[0] for k in wanted), default=top)
    mb = sizing.budget_mb(n)
    if finest == 0:      # level 0 read whole may need less than its bricks beside the fallback
        mb = min(mb, sizing.whole_level0_mb())
    return f"budget full: showing level {drawn} here; --gpu-budget {mb:g} would show level {finest}"


class ChunkCache:
    """Decompressed chunks of the levels' files, least recently used out past ``max_bytes``."""

    def __init__(self, max_bytes: int = CHUNK_CACHE_BYTES):
        self.max_bytes, self.nbytes = int(max_bytes), 0
        self._chunks: OrderedDict = OrderedDict()
        self.reads = 0                  # chunks read from the file (each decompressed once)

    def get(self, reader, index) -> np.ndarray:
        key = (id(reader), index)
        arr = self._chunks.get(key)
        if arr is not None:
            self._chunks.move_to_end(key)
            return arr
        c = reader.chunks
        region = tuple(slice(i * n, min((i + 1) * n, s)) for i, n, s in zip(index, c, reader.shape))
        arr = reader.read(region, contiguous=False)   # a view in the stored order: no copy
        self.reads += 1
        self._chunks[key] = arr
        self.nbytes += arr.nbytes
        while self.nbytes > self.max_bytes and len(self._chunks) > 1:
            _, old = self._chunks.popitem(last=False)
            self.nbytes -= old.nbytes
        return arr


def compaction_table(values: np.ndarray, raw_dtype, ids_dtype):
    """``(ids, unknown)`` lookup tables over every value of a 1- or 2-byte label dtype (indexed
    by the value's unsigned bits): the compact ID of each of the sorted ``values`` and whether a
    value is not among them (drawn as 0); None for wider dtypes (searched per voxel instead)."""
    raw_dtype = np.dtype(raw_dtype)
    if raw_dtype.itemsize > 2 or raw_dtype.kind not in "iub":
        return None
    n = 1 << (8 * raw_dtype.itemsize)
    bits = np.arange(n, dtype=np.dtype(f"u{raw_dtype.itemsize}")).view(raw_dtype)   # value of each index
    values = np.asarray(values, np.int64)
    pos = np.minimum(np.searchsorted(values, bits.astype(np.int64)), len(values) - 1)
    known = values[pos] == bits.astype(np.int64)
    ids = np.where(known, pos, 0).astype(ids_dtype)
    return ids, ~known


class _Blocks:
    """``reader[x0:x1, y0:y1, z0:z1]`` for a LevelReader (what brick_block slices), assembled
    from whole file chunks through a :class:`ChunkCache`."""

    def __init__(self, reader, chunks: ChunkCache):
        self.reader, self.shape, self.cache = reader, tuple(reader.shape), chunks

    def __getitem__(self, region):
        lo = [s.start for s in region]
        hi = [s.stop for s in region]
        out = np.empty([b - a for a, b in zip(lo, hi)], self.reader.dtype)
        c = self.reader.chunks
        ranges = [range(a // n, -(-b // n)) for a, b, n in zip(lo, hi, c)]
        for i in ranges[0]:
            for j in ranges[1]:
                for k in ranges[2]:
                    arr = self.cache.get(self.reader, (i, j, k))
                    o = np.array([i, j, k]) * c
                    a = np.maximum(lo, o)
                    b = np.minimum(hi, o + np.array(arr.shape))
                    out[a[0] - lo[0]:b[0] - lo[0], a[1] - lo[1]:b[1] - lo[1], a[2] - lo[2]:b[2] - lo[2]] = \
                        arr[a[0] - o[0]:b[0] - o[0], a[1] - o[1]:b[1] - o[1], a[2] - o[2]:b[2] - o[2]]
        return out


class ZoomCache:
    """The brick cache of one scene: level readers, the atlases, the per-frame requests.

    ``renderer``: a :class:`~tagcast.renderer.renderer.VolumeRenderer` already holding the coarse
    level (``coarse_labels``: its LabelVolume, whose values the file's labels are compacted to);
    ``budget_bytes``: for the renderer's textures and the atlases together (on a software
    rasteriser less :func:`software_reserve`: RAM for the rest of the brick path)."""

    def __init__(self, renderer, image_path, labels_path, budget_bytes: int, *, coarse_labels=None,
                 brick: int = DEFAULT_BRICK, quality: float = 1.0,
                 loads_per_frame: int = LOADS_PER_FRAME, normals: bool = True,
                 threaded: bool = False):
        from tagcast.io.zarr_io import LevelReader, level_shapes_and_affines
        from tagcast.renderer.virtual_bricks import VirtualBricks

        levels = level_shapes_and_affines(image_path)
        self.readers = [LevelReader(image_path, level=L) for L in range(len(levels))]
        self.label_readers = (None if labels_path is None else
                              [LevelReader(labels_path, level=L) for L in range(len(levels))])
        self.grid = BrickGrid(levels[0][0], brick, len(levels))
        for L, (shape, _) in enumerate(levels):
            if tuple(shape) != self.grid.level_shape(L):
                raise TagcastError(f"level {L} is {'×'.join(map(str, shape))}, not the halving of "
                                   "level 0: the brick cache needs a ceil-halving pyramid "
                                   "(rewrite it with tagcast convert)", path=image_path)
        self.affine = np.asarray(levels[0][1], float)
        self.shape = np.array(self.grid.shape)
        self.renderer, self.budget_bytes = renderer, int(budget_bytes)
        self.quality, self.loads_per_frame = float(quality), int(loads_per_frame)
        self.values = None if coarse_labels is None else np.asarray(coarse_labels.values, np.int64)
        ids_dtype = np.uint8 if coarse_labels is None else np.asarray(coarse_labels.ids).dtype
        lo, hi = renderer._range
        own = renderer.textures.gpu_bytes()
        # on a software rasteriser the budget is RAM, and the process needs some beside the atlases
        software = _software(renderer.ctx)
        self.ram_reserve = software_reserve(self.budget_bytes) if software else 0
        from tagcast.renderer.context import gl_limits

        self.sizing = CacheSizing(self.grid, own, np.dtype(ids_dtype).itemsize,
                                  normals and labels_path is not None, software,
                                  int(gl_limits(renderer.ctx)["max_3d"]), labels_path is not None)
        top = self.grid.n_levels - 1
        if self.sizing.slots(self.budget_bytes) <= self.grid.count(top):
            # the pinned fallback and one finer brick do not fit: the caller draws its own textures
            raise BrickBudgetFull(f"the brick cache's budget holds {self.sizing.slots(self.budget_bytes)} "
                                  f"bricks, not the {self.grid.count(top)} of level {top} and one more",
                                  self.sizing, self.affine)
        self.virtual = VirtualBricks(renderer.ctx, self.grid, self.budget_bytes - own - self.ram_reserve,
                                     lo=lo, hi=hi,
                                     ids_dtype=ids_dtype, normals=normals and labels_path is not None)
        self.budget_note = ""           # the budget-full hint of the last frame ("" when it fits)
        self._hint_key = None           # (view, loaded) the hint was computed for
        self.normals = normals and labels_path is not None
        self.empty = [np.zeros(self.grid.grid(L), bool) for L in range(self.grid.n_levels)]
        self.unknown_voxels = 0
        self._table = None              # (raw dtype, compaction_table) of the labels' dtype
        self.chunks = ChunkCache(CHUNK_CACHE_BYTES)
        self._skip_dirty = labels_path is not None
        self.loaded = 0                 # bricks read and uploaded so far
        self._inflight: dict = {}       # key -> Future of the reader thread
        self._pool = None
        if threaded:   # one reader: the chunk cache is not shared between threads
            from concurrent.futures import ThreadPoolExecutor

            self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="tagcast-bricks")
        self.last_plan = None
        self.over_budget = False
        gx, gy, gz = self.grid.grid(top)
        for key in [(top, i, j, k) for i in range(gx) for j in range(gy) for k in range(gz)]:
            self._load(key, pin=True)     # the fallback: the coarsest level, always resident
        self.virtual.sync()
        if self._skip_dirty:
            self.virtual.set_skip(self.skip_visible())
            self._skip_dirty = False
        renderer.virtual = self.virtual
        renderer.virtual_geometry = (tuple(int(v) for v in self.shape), self.affine)

    # ---- one brick --------------------------------------------------------------------------
    def _compact(self, raw: np.ndarray) -> np.ndarray:
        """Compact IDs of raw label values (the coarse level's table; values it lacks → 0, counted)."""
        if self.values is None:
            return raw.astype(self.virtual.ids_dtype)
        if self._table is None or self._table[0] != raw.dtype:
            self._table = (raw.dtype, compaction_table(self.values, raw.dtype, self.virtual.ids_dtype))
        table = self._table[1]
        if table is not None:       # 1- and 2-byte labels: one lookup per voxel
            ids, unknown = table
            key = raw.view(np.dtype(f"u{raw.dtype.itemsize}"))
            self.unknown_voxels += int(np.count_nonzero(unknown[key]))
            return ids[key]
        idx = np.minimum(np.searchsorted(self.values, raw), len(self.values) - 1)
        bad = self.values[idx] != raw
        self.unknown_voxels += int(bad.sum())
        idx[bad] = 0
        return idx.astype(self.virtual.ids_dtype)

    def _ids_block(self, key):
        """Compact IDs of brick ``key`` with its apron, and its normals (0 in the apron: the
        shader reads a brick's IDs and normals only inside it, through its own page entry)."""
        m = APRON + (NORMAL_MARGIN if self.normals else 0)
        ids = self._compact(brick_block(_Blocks(self.label_readers[key[0]], self.chunks), self.grid,
                                        key, apron=m))
        enc = None
        if self.normals:
            enc = np.zeros((self.virtual.edge,) * 3 + (2,), np.uint8)
            if ids.min() != ids.max():   # one ID all over the brick's reach: no boundary, no normal
                from tagcast.renderer.normals import membership_normals

                inner = (slice(m, -m),) * 3
                enc[APRON:-APRON, APRON:-APRON, APRON:-APRON] = membership_normals(ids, inner)
            n = NORMAL_MARGIN
            ids = ids[n:-n, n:-n, n:-n]
        return ids, enc

    def _mark_empty(self, key) -> None:
        """Brick ``key`` holds only background: so do all its finer bricks."""
        level, idx = key[0], np.asarray(key[1:])
        for L in range(level, -1, -1):
            s = 1 << (level - L)
            lo, hi = idx * s, (idx + 1) * s
            self.empty[L][lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]] = True
        self._skip_dirty = True

    def skip_visible(self) -> np.ndarray:
        """Per level-0 brick: False where every sample's footprint holds only background — the
        brick and its +1 neighbours on every axis are known empty (a sample in brick c reads
        voxels up to (c + 1)·B, the first voxel of the next brick)."""
        full = ~self.empty[0]
        p = np.pad(full, [(0, 1)] * 3)
        vis = np.zeros_like(full)
        for d in range(8):
            dx, dy, dz = d & 1, (d >> 1) & 1, (d >> 2) & 1
            vis |= p[dx:dx + full.shape[0], dy:dy + full.shape[1], dz:dz + full.shape[2]]
        return vis

    def _read(self, key):
        """Brick ``key``'s atlas texels — intensity, compact IDs, normals — and whether its labels
        are all background (no GL: the reader thread's work; numba on this thread alone)."""
        from tagcast.renderer.virtual_bricks import serial_numba

        with serial_numba():
            data = brick_block(_Blocks(self.readers[key[0]], self.chunks), self.grid, key)
            ids = enc = None
            if self.label_readers is not None:
                ids, enc = self._ids_block(key)
            empty = ids is not None and not ids[APRON:-APRON, APRON:-APRON, APRON:-APRON].any()
            return key, self.virtual.texels(data, ids, enc), empty

    def _apply(self, item, *, pin: bool = False) -> None:
        key, texels, empty = item
        if empty:
            self._mark_empty(key)
        self.virtual.put_texels(key, texels, pin=pin)
        self.loaded += 1

    def _load(self, key, *, pin: bool = False) -> None:
        self._apply(self._read(key), pin=pin)

    @property
    def inflight(self) -> int:
        """Bricks the reader thread is reading now (0 without one)."""
        return len(self._inflight)

    def wait_inflight(self) -> None:
        """Block until the reader thread has read every brick asked of it (tests, benchmarks)."""
        for fut in list(self._inflight.values()):
            fut.result()

    def _load_threaded(self, plan) -> None:
        """Upload the bricks the reader thread finished (at most ``loads_per_frame``, still
        wanted), then ask it for this frame's missing ones not already asked for."""
        done = [k for k, f in self._inflight.items() if f.done()]
        wanted = self.virtual.cache.wanted_now
        applied = 0
        for key in done:
            fut = self._inflight.pop(key)
            item = fut.result()           # a reading error is raised here, on the GL thread
            if (key in wanted and key not in self.virtual.cache and applied < self.loads_per_frame
                    and self.virtual.cache.can_insert()):
                self._apply(item)
                applied += 1
        for key in plan.loads:
            if (key not in self._inflight and key not in self.virtual.cache
                    and len(self._inflight) < 2 * self.loads_per_frame):
                self._inflight[key] = self._pool.submit(self._read, key)

    # ---- the frame --------------------------------------------------------------------------
    def frame(self, camera, viewport, settings=None) -> None:
        """Ask for this view's bricks and load up to ``loads_per_frame`` of the missing ones,
        nearest first; update the page table; check the GPU bytes against the budget."""
        view = ViewGeometry.of(camera, viewport)
        clip = None
        if settings is not None:
            clip = (np.asarray(settings.clip_min) * self.shape - 0.5,
                    np.asarray(settings.clip_max) * self.shape + 0.5)
        occupied = None
        if self.label_readers is not None:
            occupied = [~e for e in self.empty]
        room = self.virtual.cache.n_slots - len(self.virtual.cache.pinned)
        wanted, cut = wanted_bricks_bounded(self.grid, self.affine, view, occupied=occupied,
                                            clip_box=clip, quality=self.quality, max_bricks=room)
        plan = self.virtual.cache.plan(wanted, max_loads=self.loads_per_frame)
        if self._pool is not None:
            self._load_threaded(plan)
        else:
            for key in plan.loads:
                if self.virtual.cache.can_insert():
                    self._load(key)
        self.virtual.sync()
        if self._skip_dirty:
            self.virtual.set_skip(self.skip_visible())
            self._skip_dirty = False
        self.last_plan = self.virtual.cache.plan(wanted, max_loads=0)
        # the raymarch steps at the finest level drawn for this view (renderer._set_uniforms)
        self.virtual.step_level = min((k[0] for k in wanted if k in self.virtual.cache),
                                      default=self.grid.n_levels - 1)
        self.over_budget = self.gpu_bytes() > self.budget_bytes
        self._update_budget_note(view, wanted, occupied, clip, cut)

    def _update_budget_note(self, view, wanted, occupied, clip, cut: bool) -> None:
        """Say when the budget, not the reader, keeps this view coarser than it wants: the list was
        ``cut`` to the slots or its missing bricks have no slot.  The unbounded list is walked once
        per view and loaded-brick count."""
        plan = self.last_plan
        if not (plan.limited or cut):
            self.budget_note = ""
            return
        if plan.pending and not plan.limited:
            return                      # still loading into free slots: said once it settles
        key = (view.clip.tobytes(), view.eye.tobytes(), None if clip is None else
               tuple(np.ravel(clip)), self.loaded)
        if key == self._hint_key:
            return
        self._hint_key = key
        full = wanted_bricks(self.grid, self.affine, view, occupied=occupied, clip_box=clip,
                             quality=self.quality)
        cache = self.virtual.cache
        if all(k in cache for k in full):
            self.budget_note = ""
            return
        drawn = sorted({k[0] for k in wanted if k in cache}) or [self.grid.n_levels - 1]
        levels = f"{drawn[0]}" if drawn[0] == drawn[-1] else f"{drawn[0]}-{drawn[-1]}"
        self.budget_note = budget_hint(self.sizing, full, levels)

    @property
    def pending(self) -> int:
        return 0 if self.last_plan is None else self.last_plan.pending

    def gpu_bytes(self) -> int:
        """GPU bytes held now: the renderer's textures and the atlases with the page table."""
        return self.renderer.textures.gpu_bytes() + self.virtual.gpu_bytes()

    def resident_levels(self) -> dict[int, int]:
        """Resident bricks per level."""
        out: dict[int, int] = {}
        for key in self.virtual.cache.resident():
            out[key[0]] = out.get(key[0], 0) + 1
        return out

    def status_text(self) -> str:
        """The viewer's level indicator: what is resident, what is pending, the finest level."""
        plan = self.last_plan
        finest = "-" if plan is None or plan.finest is None else plan.finest
        pending = 0 if plan is None else plan.pending
        text = (f"bricks: {len(self.virtual.cache)} resident, {pending} pending, "
                f"finest level {finest}")
        if self.budget_note:
            text += f" ({self.budget_note})"
        if self.over_budget:
            text += f" (over the GPU budget: {self.gpu_bytes() / 2**20:.0f} MB)"
        return text

    def detach(self) -> None:
        """Stop the reader thread, stop drawing through the cache and release the atlases."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
            self._inflight.clear()
        if self.renderer.virtual is self.virtual:
            self.renderer.virtual = None
            self.renderer.virtual_geometry = None
        self.virtual.release()


class ZoomRefinement:
    """A :class:`ZoomCache` behind the interface the viewer's :class:`tagcast.viewer.refining.
    Refiner` pumps (that of :class:`tagcast.renderer.refine.Refinement`): made by
    :func:`tagcast.scene_open.open_scene` with the coarse level it reads, the cache itself is
    built on the first :meth:`pump` (the GL thread, the coarse level uploaded).  ``active`` while
    bricks are pending or the view changed since the last pump; it is never ``done`` (the state
    keeps the coarse level for slices, picking and edits; a label edit stops it)."""

    def __init__(self, image_path, labels_path, budget_bytes: int, coarse_volume, coarse_labels=None,
                 **cache_options):
        self.image_path, self.labels_path = image_path, labels_path
        self.budget_bytes = int(budget_bytes)
        self.coarse_volume, self.coarse_labels = coarse_volume, coarse_labels
        self.options = cache_options
        self.cache: ZoomCache | None = None
        self.volume = self.labels = None
        self.uploaded = True
        self.done = False
        self.error: str | None = None
        self.warning: str | None = None
        self.notes: list[str] = []
        self.revision = 0
        self._cancelled = False
        self._camera = None
        self._renderer = None
        self._pumped_view = None
        self._progress = True
        self._shown = 0              # bricks loaded when the picture was last redrawn
        #: the budget cannot hold the coarsest level's bricks: the renderer's own textures (that
        #: level) are drawn, and the indicator says what budget would show more
        self.fallback: BrickBudgetFull | None = None
        self.fallback_text = self.fallback_note = ""

    def _view(self):
        if self._camera is None:
            return None
        last = None if self._renderer is None else self._renderer._last_view
        return self._camera.key(), None if last is None else last[1]

    @property
    def active(self) -> bool:
        if self._cancelled or self.error is not None:
            return False
        if self._view() != self._pumped_view:
            return True          # a new view: new requests (or, in the fallback, a new hint)
        if self.cache is None:
            return self.fallback is None
        # bricks pending, and the last pump could load some (a view wanting more bricks than the
        # budget holds stops asking until the view changes)
        return self.cache.pending > 0 and (self._progress or self.cache.inflight > 0)

    def _redraw_due(self) -> bool:
        """Whether the bricks loaded since the picture was last redrawn are worth a redraw: all
        that is wanted is in, or they are at least :data:`REDRAW_SHARE` of the bricks shown then
        (each redraw shows ≥ 1.5 × the bricks of the last).  A redraw of a zoomed 1280×800 view
        costs ~1.6 s of CPU on llvmpipe; a redraw per batch of 8 bricks took 434 CPU s over 300
        frames of ``view --focus 3 --frame-focus`` on the 4 GB file, against 12 s refining."""
        new = self.cache.loaded - self._shown
        if new <= 0:
            return False
        # nothing more is coming: all wanted bricks are in, or none can be loaded (budget full)
        idle = self.cache.inflight == 0 and (self.cache.pending == 0 or not self._progress)
        return idle or new >= max(self.cache.loads_per_frame, REDRAW_SHARE * self._shown)

    @property
    def reader_started(self) -> bool:
        return self.cache is not None

    def reorder(self, renderer, camera, lut=None) -> None:
        """Nothing to re-sort: every pump asks for the view's bricks afresh."""

    def pump(self, renderer, camera=None, lut=None, *, apply_ms=None, normals: bool = True) -> None:
        """One frame: build the cache on the first call, then load this view's missing bricks."""
        if not self.active or camera is None:
            return
        self._camera, self._renderer = camera, renderer
        size = (512, 512) if renderer._last_view is None else renderer._last_view[1]
        if self.cache is None and self.fallback is None:
            options = {"threaded": True, **self.options}   # the viewer reads off the GL thread
            try:
                self.cache = ZoomCache(renderer, self.image_path, self.labels_path, self.budget_bytes,
                                       coarse_labels=self.coarse_labels, **options)
            except BrickBudgetFull as full:
                self.fallback = full
            else:
                self._shown = self.cache.loaded      # the coarsest level: drawn with this revision
                self.revision += 1
        if self.fallback is not None:
            self._fallback_hint(camera, size)
            return
        before = self.cache.loaded
        self.cache.frame(camera, size)
        self._pumped_view = self._view()
        self._progress = self.cache.loaded != before
        if self._redraw_due():
            self._shown = self.cache.loaded
            self.revision += 1
        if self.cache.unknown_voxels and self.warning is None:
            n = self.cache.unknown_voxels
            self.warning = (f"{count(n, 'voxel')} {noun(n, 'holds', 'hold')} label values the "
                            "coarse level does not list: drawn as background")

    def _fallback_hint(self, camera, size) -> None:
        """The indicator when the cache could not be built: the level drawn and the budget this
        view's bricks need (every brick in view counted: which are empty is not known yet)."""
        self._pumped_view = self._view()
        sizing = self.fallback.sizing
        grid, top = sizing.grid, sizing.grid.n_levels - 1
        shape = tuple(self.coarse_volume.data.shape[:3])
        drawn = next((L for L in range(grid.n_levels) if grid.level_shape(L) == shape), top)
        wanted = wanted_bricks(grid, self.fallback.affine, ViewGeometry.of(camera, size))
        self.fallback_note = budget_hint(sizing, wanted, str(drawn))
        self.fallback_text = f"level {drawn} of 0-{top} ({self.fallback_note})"

    @property
    def budget_note(self) -> str:
        """``budget full: showing level L here; --gpu-budget N would show level M`` while the
        budget keeps this view coarser than it wants, else "" (the viewer's status line)."""
        if self._cancelled:
            return ""
        if self.fallback is not None:
            return self.fallback_note
        return "" if self.cache is None else self.cache.budget_note

    def status_text(self) -> str:
        if self._cancelled:
            return ""
        if self.fallback is not None:
            return self.fallback_text
        return "bricks: starting" if self.cache is None else self.cache.status_text()

    def cancel(self, timeout: float = 5.0) -> None:
        """Stop and release the atlases (the renderer draws its own textures again)."""
        self._cancelled = True
        if self.cache is not None:
            self.cache.detach()
            self.cache = None
