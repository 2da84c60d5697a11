"""A GPU brick cache over every pyramid level: which bricks a frame wants, and where they live.

Virtual texturing as neuroglancer, BigVolumeViewer and Gigavoxels do it, CPU side only (no GL;
the textures are :mod:`tagcast.renderer.virtual_bricks`):

* :class:`BrickGrid` — bricks of ``brick`` voxels per axis at each level of a ceil-halving
  pyramid (:mod:`tagcast.model.pyramid`): level-L voxel j covers level-0 voxels
  2^L·j .. 2^L·(j + 1) − 1, so level-L brick b covers level-(L−1) bricks 2b and 2b + 1 per axis.
* :func:`wanted_bricks` — the request list of one frame: an octree walk from the coarsest level
  down, keeping the bricks in the view frustum (and holding a visible object, inside the clip
  box), refining a brick while one of its voxels would still cover less than ``1 / quality``
  pixels' worth of screen at its nearest point to the eye — the screen-space voxel footprint.
  Zooming in asks for finer levels near the view centre; far bricks stay coarse.  Nearest first.
* :class:`BrickCache` — a fixed number of slots (the budget divided by one slot's bytes), least
  recently used first out; pinned bricks (the coarsest level: the fallback that always covers
  the volume) and the bricks the current frame asked for are never evicted.
* :class:`PageTable` — one entry per level-0 brick: the finest *resident* level covering it and
  the offset from that level's voxel coordinates to the atlas texel, so the shader reads
  ``atlas[(c >> level) + offset]`` for level-0 voxel c (coarser data where the fine brick is not
  resident: a coarser level of a label-preserving pyramid holds no foreign IDs).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from tagcast.errors import TagcastError
from tagcast.model.pyramid import level_shape

#: texels of apron on each side of a stored brick, so trilinear reads inside it never leave it
APRON = 1
#: the page entry's level where nothing is resident: c >> 31 = 0, so every voxel of the brick reads
#: texel (APRON, APRON, APRON) of atlas slot 0, which holds zeros
NONE_LEVEL = 31


# ---- the grid -------------------------------------------------------------------------------
@dataclass(frozen=True)
class BrickGrid:
    """Bricks of ``brick`` voxels (a power of two) per axis at ``n_levels`` pyramid levels of a
    level-0 volume of ``shape``."""

    shape: tuple
    brick: int
    n_levels: int

    def __post_init__(self):
        b = int(self.brick)
        if b < 2 or b & (b - 1):
            raise TagcastError(f"brick size must be a power of two ≥ 2, got {self.brick}")
        if int(self.n_levels) < 1:
            raise TagcastError(f"a brick grid needs at least one level, got {self.n_levels}")
        object.__setattr__(self, "shape", tuple(int(v) for v in self.shape))

    @property
    def log2_brick(self) -> int:
        return int(self.brick).bit_length() - 1

    def level_shape(self, level: int) -> tuple:
        return level_shape(self.shape, level)

    def grid(self, level: int) -> tuple:
        """Bricks per axis at ``level``."""
        return tuple(-(-n // self.brick) for n in self.level_shape(level))

    def count(self, level: int) -> int:
        return int(np.prod(self.grid(level)))

    def voxel_box(self, level: int, idx) -> tuple[np.ndarray, np.ndarray]:
        """Level-0 voxel box [lo, hi) of level-``level`` bricks ``idx`` ((N, 3) or (3,)), clipped."""
        idx = np.asarray(idx, np.int64)
        span = self.brick << level
        lo = idx * span
        hi = np.minimum((idx + 1) * span, np.asarray(self.shape))
        return lo, hi


def occupancy_levels(occupied0: np.ndarray, n_levels: int) -> list[np.ndarray]:
    """Per level, which bricks hold something visible, from the level-0 bricks' flags: a parent is
    occupied when any child is (ceil-halving, like the grid)."""
    out = [np.asarray(occupied0, bool)]
    for _ in range(1, n_levels):
        a = out[-1]
        pad = [(0, n % 2) for n in a.shape]
        a = np.pad(a, pad)
        nx, ny, nz = a.shape
        out.append(a.reshape(nx // 2, 2, ny // 2, 2, nz // 2, 2).any(axis=(1, 3, 5)))
    return out


# ---- the level a brick needs ------------------------------------------------------------------
@dataclass(frozen=True)
class ViewGeometry:
    """What the level choice needs of a camera: clip matrix, eye, pixels per millimetre at a
    distance (perspective: ``focal_px / distance``; orthographic: constant)."""

    clip: np.ndarray          # 4×4 world → clip
    eye: np.ndarray           # world (mm)
    focal_px: float           # perspective: pixels per (mm / mm of distance)
    ortho_px_per_mm: float | None

    @classmethod
    def of(cls, camera, viewport) -> "ViewGeometry":
        """From an :class:`~tagcast.model.camera.OrbitCamera` and a (w, h) viewport in pixels."""
        w, h = (int(v) for v in viewport[-2:])
        proj = camera.projection_matrix(w / h)
        clip = proj @ camera.view_matrix()
        if camera.orthographic:
            return cls(clip, np.asarray(camera.eye(), float), 0.0,
                       h / (2.0 * camera.radius / max(camera.zoom, 1e-6)))
        focal = (h / 2.0) / math.tan(math.radians(camera.fov) / 2.0)
        return cls(clip, np.asarray(camera.eye(), float), focal, None)

    def px_per_mm(self, dist: np.ndarray) -> np.ndarray:
        if self.ortho_px_per_mm is not None:
            return np.full(np.shape(dist), self.ortho_px_per_mm)
        return self.focal_px / np.maximum(dist, 1e-6)


def wanted_level(voxel_px: np.ndarray, n_levels: int, quality: float = 1.0) -> np.ndarray:
    """The coarsest level whose voxels still cover at most ``1 / quality`` pixels, for a level-0
    voxel footprint of ``voxel_px`` pixels: 0 when zoomed in past one voxel per pixel."""
    v = np.maximum(np.asarray(voxel_px, float) * quality, 1e-12)
    lv = np.floor(-np.log2(v))
    return np.clip(lv, 0, n_levels - 1).astype(np.int64)


def _corners_world(grid: BrickGrid, level: int, idx: np.ndarray, affine: np.ndarray) -> np.ndarray:
    lo, hi = grid.voxel_box(level, idx)
    lo, hi = lo - 0.5, hi - 0.5                    # voxel faces
    pts = np.stack([np.stack([np.where(k & 1, hi[:, 0], lo[:, 0]), np.where(k & 2, hi[:, 1], lo[:, 1]),
                              np.where(k & 4, hi[:, 2], lo[:, 2]), np.ones(len(idx))], axis=1)
                    for k in range(8)], axis=1)   # (N, 8, 4)
    return pts @ np.asarray(affine, float).T


def _in_frustum(corners: np.ndarray, clip: np.ndarray) -> np.ndarray:
    """False for bricks whose 8 corners all lie outside one clip plane."""
    c = corners @ clip.T                            # (N, 8, 4)
    x, y, z, w = c[..., 0], c[..., 1], c[..., 2], c[..., 3]
    out = np.zeros(len(c), bool)
    for a in (x, y, z):
        out |= (a < -w).all(1) | (a > w).all(1)
    return ~out


def _nearest_distance(corners: np.ndarray, eye: np.ndarray) -> np.ndarray:
    """Distance from the eye to each brick's world-space bounding box (0 inside it)."""
    lo, hi = corners[..., :3].min(1), corners[..., :3].max(1)
    d = np.maximum(np.maximum(lo - eye, eye - hi), 0.0)
    return np.linalg.norm(d, axis=1)


def wanted_bricks(grid: BrickGrid, affine, view: ViewGeometry, *, occupied=None, clip_box=None,
                  quality: float = 1.0, max_bricks: int | None = None) -> list[tuple]:
    """The bricks this frame wants (:func:`wanted_bricks_bounded` without whether it was cut)."""
    return wanted_bricks_bounded(grid, affine, view, occupied=occupied, clip_box=clip_box,
                                 quality=quality, max_bricks=max_bricks)[0]


def wanted_bricks_bounded(grid: BrickGrid, affine, view: ViewGeometry, *, occupied=None,
                          clip_box=None, quality: float = 1.0,
                          max_bricks: int | None = None) -> tuple[list[tuple], bool]:
    """The bricks this frame wants, as ``(level, i, j, k)``, nearest the eye first.

    Walks from the coarsest level down: a brick in the frustum (and, with ``occupied`` — one
    bool array per level, :func:`occupancy_levels` — holding a visible object; inside
    ``clip_box`` = (lo, hi) level-0 voxels) is split into its children while its level is coarser
    than :func:`wanted_level` at its nearest point, else requested.  Together the requested
    bricks tile the visible part of the volume once.  ``max_bricks``: stop splitting (keep the
    coarser brick) once the list would grow past this; the second value says whether it did."""
    affine = np.asarray(affine, float)
    voxel_mm = float(np.linalg.norm(affine[:3, :3], axis=0).min())
    top = grid.n_levels - 1
    gx, gy, gz = grid.grid(top)
    cand = np.stack(np.meshgrid(np.arange(gx), np.arange(gy), np.arange(gz), indexing="ij"), -1).reshape(-1, 3)
    out: list[tuple[float, tuple]] = []
    cut = False
    for level in range(top, -1, -1):
        if not len(cand):
            break
        g = np.asarray(grid.grid(level))
        cand = cand[(cand < g).all(1)]
        if occupied is not None:
            occ = np.asarray(occupied[level], bool)
            cand = cand[occ[cand[:, 0], cand[:, 1], cand[:, 2]]]
        if clip_box is not None:
            lo, hi = grid.voxel_box(level, cand)
            blo, bhi = np.asarray(clip_box[0], float), np.asarray(clip_box[1], float)
            cand = cand[((hi > blo) & (lo < bhi)).all(1)]
        if not len(cand):
            break
        corners = _corners_world(grid, level, cand, affine)
        keep = _in_frustum(corners, view.clip)
        cand, corners = cand[keep], corners[keep]
        dist = _nearest_distance(corners, view.eye)
        want = wanted_level(voxel_mm * view.px_per_mm(dist), grid.n_levels, quality)
        split = want < level
        if max_bricks is not None:   # split the nearest first, while the list stays within bounds
            order = np.flatnonzero(split)[np.argsort(dist[split], kind="stable")]
            held = order[max(0, (max_bricks - len(out) - len(cand)) // 7):]
            cut |= bool(len(held))
            split[held] = False
        for b, d in zip(cand[~split], dist[~split]):
            out.append((float(d), (level, int(b[0]), int(b[1]), int(b[2]))))
        parents = cand[split]
        kids = (parents[:, None, :] * 2 + np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1]
                                                    for i in range(8)])[None]).reshape(-1, 3)
        cand = kids
    out.sort(key=lambda t: t[0])
    return [k for _, k in out], cut


# ---- the slots ----------------------------------------------------------------------------------
def slot_bytes(brick: int, *, ids_bytes: int = 1, normals: bool = True, intensity: bool = True) -> int:
    """GPU bytes of one atlas slot: (brick + 2 · apron)³ texels of intensity (R16), IDs and
    normals (RG8)."""
    per = (2 if intensity else 0) + int(ids_bytes) + (2 if normals else 0)
    return (int(brick) + 2 * APRON) ** 3 * per


def atlas_layout(n_slots: int, slot_edge: int, max_3d: int = 2048) -> tuple[int, int, int]:
    """Slots per axis (sx, sy, sz) of an atlas holding at most ``n_slots`` slots of
    ``slot_edge`` texels, each axis within ``max_3d`` texels (never more slots than asked: the
    budget holds).  As many z layers as the limit allows, so one layer of sx · sy slots — the
    step the atlases grow by (:mod:`tagcast.renderer.virtual_bricks`) — is small."""
    if n_slots < 1:
        raise TagcastError("the brick cache's budget holds no brick; raise --gpu-budget")
    cap = max(1, max_3d // slot_edge)
    best = (1, 1, 1)
    for sz in range(min(cap, n_slots), 0, -1):   # the tallest layout that keeps most of the slots
        per_layer = n_slots // sz
        sy = min(cap, max(1, math.isqrt(per_layer)))
        sx = min(cap, max(1, per_layer // sy))
        if sx * sy * sz > best[0] * best[1] * best[2]:
            best = (sx, sy, sz)
        if sx * sy * sz >= 0.95 * n_slots or sz * cap * cap < 0.95 * n_slots:
            break
    return best


@dataclass
class FramePlan:
    """One frame's bookkeeping: bricks to read and upload now (in order), how many wanted bricks
    are not resident yet, and the finest level among the wanted ones."""

    loads: list = field(default_factory=list)
    pending: int = 0
    wanted: int = 0
    finest: int | None = None
    #: slots free or evictable after this frame's loads: 0 with bricks pending = the budget is full
    room: int = 0

    @property
    def limited(self) -> bool:
        """Wanted bricks wait that no slot can take: the budget, not the reader, holds them back."""
        return self.pending > len(self.loads) and self.room <= 0


class BrickCache:
    """``n_slots`` slots, least recently used first out; pinned and currently wanted bricks stay."""

    def __init__(self, n_slots: int):
        if n_slots < 1:
            raise TagcastError("the brick cache needs at least one slot")
        self.n_slots = int(n_slots)
        self._lru: OrderedDict[tuple, int] = OrderedDict()   # key -> slot, oldest first
        self._free = list(range(self.n_slots - 1, -1, -1))
        self.pinned: set[tuple] = set()
        self._protected: set[tuple] = set()
        self.evictions = 0

    def __contains__(self, key) -> bool:
        return key in self._lru

    def __len__(self) -> int:
        return len(self._lru)

    def slot(self, key) -> int | None:
        return self._lru.get(key)

    def resident(self) -> dict:
        return dict(self._lru)

    @property
    def wanted_now(self) -> frozenset:
        """The bricks the last :meth:`plan` was asked for (kept from eviction this frame)."""
        return frozenset(self._protected)

    def touch(self, key) -> None:
        if key in self._lru:
            self._lru.move_to_end(key)

    def _victim(self):
        for key in self._lru:                       # oldest first
            if key not in self.pinned and key not in self._protected:
                return key
        return None

    def can_insert(self) -> bool:
        return bool(self._free) or self._victim() is not None

    def room(self) -> int:
        """Slots a new brick may take now: free ones and those of bricks neither pinned nor
        wanted this frame (never the only cover of a visible region: the pinned coarsest level
        covers every region, and a wanted brick is kept)."""
        return len(self._free) + sum(1 for k in self._lru if k not in self.pinned and k not in self._protected)

    def insert(self, key, *, pin: bool = False) -> tuple[int, tuple | None]:
        """Give ``key`` a slot: a free one, else the least recently used evictable brick's.
        Returns (slot, evicted key or None)."""
        if key in self._lru:
            self.touch(key)
            if pin:
                self.pinned.add(key)
            return self._lru[key], None
        evicted = None
        if self._free:
            slot = self._free.pop()
        else:
            evicted = self._victim()
            if evicted is None:
                # a caller bug, not a user's: plan() lists only the loads there is room for and
                # ZoomCache pins the coarsest level only when it fits
                raise TagcastError("no brick cache slot is free or evictable (insert without room)")
            slot = self._lru.pop(evicted)
            self.evictions += 1
        self._lru[key] = slot
        if pin:
            self.pinned.add(key)
        return slot, evicted

    def plan(self, wanted: list, *, max_loads: int | None = None) -> FramePlan:
        """Mark this frame's ``wanted`` bricks (nearest first) most recently used and protected
        from eviction, and list those to load, nearest first, as many as free + evictable slots
        allow (and at most ``max_loads``)."""
        self._protected = set(wanted)
        for key in reversed(wanted):                # nearest ends most recent
            self.touch(key)
        missing = [k for k in wanted if k not in self._lru]
        room = self.room()
        n = min(len(missing), room, len(missing) if max_loads is None else max_loads)
        return FramePlan(loads=missing[:n], pending=len(missing), wanted=len(wanted),
                         finest=min((k[0] for k in wanted), default=None), room=room - n)


# ---- the page table -----------------------------------------------------------------------------
class PageTable:
    """Per level-0 brick: (offset x, y, z, level) of the finest resident level covering it —
    atlas texel = (c >> level) + offset for level-0 voxel c — or :data:`NONE_LEVEL` (nothing
    resident: the all-zero slot 0, the shader draws nothing there)."""

    def __init__(self, grid: BrickGrid, layout: tuple[int, int, int]):
        self.grid = grid
        self.layout = tuple(int(v) for v in layout)
        self.slot_edge = grid.brick + 2 * APRON
        self._slot_of = [np.full(grid.grid(L), -1, np.int32) for L in range(grid.n_levels)]
        self.entries = np.full(grid.grid(0) + (4,), APRON, np.int32)
        self.entries[..., 3] = NONE_LEVEL
        self.dirty: list[tuple] = []                 # level-0 brick boxes changed since taken

    def slot_origin(self, slot: int) -> np.ndarray:
        """Atlas texel of slot ``slot``'s corner (apron included)."""
        sx, sy, _ = self.layout
        return np.array([slot % sx, (slot // sx) % sy, slot // (sx * sy)], np.int64) * self.slot_edge

    def set(self, key, slot: int | None) -> None:
        """Brick ``key`` = (level, i, j, k) now lives in ``slot`` (None: no longer resident)."""
        level, idx = key[0], key[1:]
        self._slot_of[level][idx] = -1 if slot is None else int(slot)
        g0 = np.asarray(self.grid.grid(0))
        lo = np.minimum(np.asarray(idx) << level, g0)
        hi = np.minimum((np.asarray(idx) + 1) << level, g0)
        self._refresh(lo, hi)
        self.dirty.append((tuple(int(v) for v in lo), tuple(int(v) for v in hi)))

    def _refresh(self, lo, hi) -> None:
        f = np.stack(np.meshgrid(*[np.arange(a, b) for a, b in zip(lo, hi)], indexing="ij"), -1)
        ent = np.full(f.shape[:3] + (4,), APRON, np.int64)
        ent[..., 3] = NONE_LEVEL
        for level in range(self.grid.n_levels - 1, -1, -1):   # finer levels overwrite coarser
            b = f >> level
            s = self._slot_of[level][b[..., 0], b[..., 1], b[..., 2]]
            have = s >= 0
            if not have.any():
                continue
            sx, sy, _ = self.layout
            sl = s[have].astype(np.int64)
            origin = np.stack([sl % sx, (sl // sx) % sy, sl // (sx * sy)], -1) * self.slot_edge
            ent[have, :3] = origin + APRON - b[have] * self.grid.brick
            ent[have, 3] = level
        self.entries[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]] = ent

    def take_dirty(self) -> list[tuple]:
        """The level-0 brick boxes changed since the last call (merged into one bounding box)."""
        if not self.dirty:
            return []
        lo = tuple(min(d[0][a] for d in self.dirty) for a in range(3))
        hi = tuple(max(d[1][a] for d in self.dirty) for a in range(3))
        self.dirty = []
        return [(lo, hi)]

    def level_map(self) -> np.ndarray:
        """The level drawn per level-0 brick (``n_levels``: nothing resident)."""
        lv = self.entries[..., 3]
        return np.where(lv == NONE_LEVEL, self.grid.n_levels, lv)


# ---- brick contents ------------------------------------------------------------------------------
def brick_block(level_data: np.ndarray, grid: BrickGrid, key, *, apron: int = APRON) -> np.ndarray:
    """Brick ``key``'s voxels of its level's array (X, Y, Z[, C]) with ``apron`` voxels each side,
    edges repeated (clamp to edge) where the brick passes the level's faces: (B + 2a)³[, C]."""
    idx = np.asarray(key[1:], np.int64)
    shape = np.asarray(level_data.shape[:3])
    lo = idx * grid.brick - apron
    hi = lo + grid.brick + 2 * apron
    clo, chi = np.clip(lo, 0, shape), np.clip(hi, 0, shape)
    part = np.asarray(level_data[clo[0]:chi[0], clo[1]:chi[1], clo[2]:chi[2]])
    pad = [(int(a), int(b)) for a, b in zip(clo - lo, hi - chi)] + [(0, 0)] * (part.ndim - 3)
    return np.pad(part, pad, mode="edge")
