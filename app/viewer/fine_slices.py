"""Slice views at the resolution the screen needs, read on demand from the finer levels.

In a brick-cache scene (:mod:`tagcast.viewer.fine_levels`) the state's slice pictures are the
coarse level's.  Each frame :meth:`SlicePlanes.tile` works out, for one slice view, the level
whose voxels are no bigger than a screen pixel there (level 0 when zoomed in: Ctrl+wheel, the
maximised view) and the part of its plane the view shows; when that level is finer than the
state's it reads just that part of the plane — whole file chunks through a chunk cache, so the
next planes of a scroll come from memory — in one background thread, as napari's multiscale
slicing reads the visible part of the level it picks.  Until the plane arrives the view shows the
finest level it already has for that plane, the coarse picture at worst (with "pending" in its
header); the picture is composed as the coarse one (window/level, the label overlay with the
state's LUT, the crosshair at the level-0 cursor) and drawn over it, in the same rectangle.

Labels are compacted with the state's value table; a value only a finer level holds is drawn
as background (no foreign colours).  Everything here is bounded: at most ``PLANE_BYTES`` of
planes and ``CHUNK_BYTES`` of decompressed chunks are kept.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from tagcast.model import slices

#: the visible part of a plane is read in multiples of this many pixels of its level (a pan
#: within them reuses the plane read)
TILE = 64
#: bytes of plane pictures' data (intensity + labels) kept, least recently used out
PLANE_BYTES = 64 << 20
#: decompressed file chunks kept by the reader thread: a 4× zoomed level-0 view of the 4 GB CT
#: at 1280×800 (128³ chunks) touches 20 image + 20 label chunks (120 MB), which then serve the
#: next planes of a scroll (96 MB held too few: every plane decompressed its chunks again)
CHUNK_BYTES = 160 << 20
#: a plane part of more pixels than this is first read this many levels coarser, shown while
#: it is read (a whole level-0 axial plane of the 4 GB CT decompresses 130 + 130 chunks)
PREVIEW_PIXELS = 512 * 512
PREVIEW_LEVELS = 2
#: a big part (over PREVIEW_PIXELS) is read with this many planes in the scroll's direction, in
#: one block: its chunks (too many to keep: a 128³-chunked whole level-0 axial plane of the 4 GB
#: CT is 780 MB of them) are decompressed once for all of them
AHEAD = 8


@dataclass(frozen=True)
class PlaneKey:
    """One read: ``rows``/``cols`` (start, stop) of plane ``index`` of ``level`` in ``view``'s
    picture, in that level's pixels (the picture is ``width``×``height`` of them)."""

    view: str
    level: int
    index: int
    rows: tuple[int, int]
    cols: tuple[int, int]


@dataclass
class Tile:
    """What a slice view draws over its coarse picture: ``texture`` at screen ``rect`` (x, y, w,
    h); ``level`` drawn, ``wanted`` the level the screen needs (``pending`` while it is not)."""

    texture: object
    rect: tuple[float, float, float, float]
    level: int
    wanted: int

    @property
    def pending(self) -> bool:
        return self.level != self.wanted


def wanted_level(fine, view: str, rect, fb_scale=(1.0, 1.0)) -> int:
    """The coarsest level whose voxels are at most one screen pixel in ``view`` drawn in virtual
    ``rect`` (x, y, w, h window units), never coarser than the state's."""
    a, b = slices.IN_PLANE[view]
    w_px = max(rect[2] * fb_scale[0], 1e-6)
    h_px = max(rect[3] * fb_scale[1], 1e-6)
    per_px = min(fine.coarse_shape[a] * fine.factor / w_px, fine.coarse_shape[b] * fine.factor / h_px)
    level = int(math.floor(math.log2(per_px))) if per_px >= 1 else 0
    return min(max(level, 0), fine.level)


def picture_size(fine, view: str, level: int) -> tuple[int, int]:
    """(rows, cols) of ``view``'s whole picture in ``level`` pixels: the coarse picture's extent,
    which may pass the level's last voxel by less than a coarse voxel (ceil halving)."""
    a, b = slices.IN_PLANE[view]
    s = 1 << (fine.level - level)
    return int(fine.coarse_shape[b] * s), int(fine.coarse_shape[a] * s)


def plane_key(fine, view: str, level: int, cursor0, rect, clip) -> PlaneKey | None:
    """The read that covers the part of ``view``'s plane visible in ``clip`` (x, y, w, h) when
    its whole picture is drawn at ``rect``; None when none of it is visible."""
    rows, cols = picture_size(fine, view, level)
    x, y, w, h = rect

    def span(lo, hi, n):
        a = max(0, math.floor(lo * n / TILE) * TILE)
        b = min(n, math.ceil(hi * n / TILE) * TILE)
        return (int(a), int(b)) if b > a else None

    cs = span((clip[0] - x) / w, (clip[0] + clip[2] - x) / w, cols)
    rs = span((clip[1] - y) / h, (clip[1] + clip[3] - y) / h, rows)
    if cs is None or rs is None:
        return None
    index = int(cursor0[slices.fixed_axis(view)]) >> level
    return PlaneKey(view, level, index, rs, cs)


def read_planes(fine, keys: list[PlaneKey], chunks) -> list:
    """``[(key, plane), …]`` for the same part of consecutive planes (``keys`` in index order,
    one view, level and part): one block read, so each file chunk is decompressed once for all
    of them; ``plane`` is ``(rows, cols, intensity, labels)``: the part of the key's plane that
    lies in the level's voxels — its (row, col) origin in the picture and its 2D arrays (labels
    raw, or None)."""
    from tagcast.renderer.zoom_cache import _Blocks

    key = keys[0]
    axis = slices.fixed_axis(key.view)
    a, b = slices.IN_PLANE[key.view]
    shape = fine.shapes[key.level]
    height, width = picture_size(fine, key.view, key.level)
    # picture column c shows voxel a = width - 1 - c (radiological, slices.extract's rule)
    a_lo, a_hi = max(0, width - key.cols[1]), min(int(shape[a]), width - key.cols[0])
    b_lo, b_hi = max(0, height - key.rows[1]), min(int(shape[b]), height - key.rows[0])
    if a_hi <= a_lo or b_hi <= b_lo:
        return [(k, None) for k in keys]
    region = [None, None, None]
    region[axis] = slice(key.index, keys[-1].index + 1)
    region[a], region[b] = slice(a_lo, a_hi), slice(b_lo, b_hi)
    origin = (height - b_hi, width - a_hi)
    image = _Blocks(fine.image[key.level], chunks)[tuple(region)]
    labels = (None if fine.label_readers is None else
              _Blocks(fine.label_readers[key.level], chunks)[tuple(region)])
    out = []
    for n, k in enumerate(keys):
        lab = None if labels is None else np.ascontiguousarray(slices.extract(labels, k.view, n))
        out.append((k, (origin[0], origin[1], np.ascontiguousarray(slices.extract(image, k.view, n)), lab)))
    return out


def ahead_keys(fine, key: PlaneKey, direction: int, count: int) -> list[PlaneKey]:
    """``key`` and up to ``count - 1`` planes after it in ``direction`` (±1), within its file
    chunk along the view's axis (the chunks a read decompresses anyway), in index order."""
    axis = slices.fixed_axis(key.view)
    n = int(fine.shapes[key.level][axis])
    chunk = int(fine.image[key.level].chunks[axis])
    start = key.index // chunk * chunk
    if direction >= 0:
        lo, hi = key.index, min(key.index + count, start + chunk, n)
    else:
        lo, hi = max(key.index - count + 1, start, 0), key.index + 1
    return [PlaneKey(key.view, key.level, i, key.rows, key.cols) for i in range(lo, hi)]


_TABLES: dict = {}     # (values, raw dtype) -> compaction table of a 1- or 2-byte label dtype


def compact(raw: np.ndarray, values: np.ndarray, ids_dtype=np.uint16) -> np.ndarray:
    """Compact IDs of raw label values in the sorted ``values`` table; values not in it → 0
    (a lookup table over the dtype's values for 1- and 2-byte labels, as the brick cache does:
    a level-0 plane of 1.9 M voxels took 33 ms by search, 3 ms by table)."""
    from tagcast.renderer.zoom_cache import compaction_table

    values = np.asarray(values, np.int64)
    key = (values.tobytes(), raw.dtype.str)
    if key not in _TABLES:
        if len(_TABLES) > 8:
            _TABLES.clear()
        _TABLES[key] = compaction_table(values, raw.dtype, ids_dtype)
    table = _TABLES[key]
    if table is not None:
        bits = raw.view(np.dtype(f"u{raw.dtype.itemsize}"))
        return table[0][bits]
    flat = raw.astype(np.int64, copy=False)
    pos = np.minimum(np.searchsorted(values, flat), len(values) - 1)
    return np.where(values[pos] == flat, pos, 0).astype(ids_dtype)


class SlicePlanes:
    """The frame's fine slice pictures: one reader thread, the planes read, one texture a view."""

    def __init__(self):
        self._pool = None
        self._fine = None                       # the FineLevels the reads are for
        self._state = None                      # the state a reading error is reported to
        self._last_plane: dict[str, tuple] = {}   # per view, the level-0 plane it last drew
        self._direction: dict[str, int] = {}      # per view, which way it last scrolled (±1)
        self._chunks = None
        self._futures: dict[PlaneKey, object] = {}
        self._planes: OrderedDict[PlaneKey, tuple] = OrderedDict()
        self._bytes = 0
        self._tex: dict[str, object] = {}
        self._tex_key: dict[str, tuple] = {}
        self.reads = 0                          # planes read from the file
        self.shown: dict[str, Tile | None] = {}

    # ---- the reader thread -----------------------------------------------------------------
    def _reset(self, fine) -> None:
        self.cancel(wait=False)
        from tagcast.renderer.zoom_cache import ChunkCache

        self._fine, self._chunks = fine, ChunkCache(CHUNK_BYTES)
        self._planes.clear()
        self._bytes = 0

    def _submit(self, key: PlaneKey, direction: int = 1) -> None:
        """Ask the reader thread for ``key``'s plane part — with the next planes in ``direction``
        when the part is big (:data:`AHEAD` planes, within the file chunk)."""
        if self._pool is None:
            from concurrent.futures import ThreadPoolExecutor

            self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="tagcast-slices")
        big = (key.rows[1] - key.rows[0]) * (key.cols[1] - key.cols[0]) > PREVIEW_PIXELS
        keys = [k for k in ahead_keys(self._fine, key, direction, AHEAD if big else 1)
                if k == key or (k not in self._planes and k not in self._futures)]
        keys = _consecutive(keys, key)         # one block read: consecutive planes only
        fut = self._pool.submit(read_planes, self._fine, keys, self._chunks)
        fut.tagcast_keys = keys
        for k in keys:
            self._futures[k] = fut

    def _collect(self, wanted: set | None = None) -> None:
        """Keep the planes the thread finished; with ``wanted``, drop the queued reads of which
        no plane is wanted."""
        futures = {id(f): f for f in self._futures.values()}
        for fut in futures.values():
            keys = fut.tagcast_keys
            if fut.done():
                for k in keys:
                    self._futures.pop(k, None)
                try:
                    planes = fut.result()
                except Exception as err:  # noqa: BLE001 - a corrupt chunk: said once, coarse shown
                    planes = [(k, None) for k in keys]
                    if self._state is not None:
                        self._state.error = f"cannot read a finer slice plane: {err}"
                self.reads += 1
                for k, plane in planes:
                    self._keep(k, plane)     # None: not read again, the coarse picture stays
            elif wanted is not None and not wanted & set(keys) and fut.cancel():
                for k in keys:
                    self._futures.pop(k, None)

    def _keep(self, key: PlaneKey, plane) -> None:
        size = 0 if plane is None else plane[2].nbytes + (0 if plane[3] is None else plane[3].nbytes)
        self._planes[key] = (plane, size)
        self._bytes += size
        while self._bytes > PLANE_BYTES and len(self._planes) > 1:
            _, (_, old) = self._planes.popitem(last=False)
            self._bytes -= old

    @property
    def pending(self) -> int:
        """Plane reads asked for and not yet shown."""
        return len({id(f) for f in self._futures.values()})

    def wait(self) -> None:
        """Block until every read asked for is done (tests and benchmarks count, never time);
        a read's error is the next frame's to report."""
        from concurrent.futures import wait

        wait(list(self._futures.values()))

    def cancel(self, *, wait: bool = True) -> None:
        """Stop the reader thread (queued reads dropped; a read under way finishes — waited for
        unless ``wait`` is False: another scene opened, its result is not needed)."""
        if self._pool is not None:
            self._pool.shutdown(wait=wait, cancel_futures=True)
            self._pool = None
        self._futures.clear()

    # ---- per frame -------------------------------------------------------------------------
    def begin_frame(self, state):
        """Start of the slice views' frame: the FineLevels to draw from (None: coarse only)."""
        from tagcast.viewer.fine_levels import fine_levels

        fine = fine_levels(state)
        self._state = state
        if fine is not self._fine:
            self._reset(fine)
        self._wanted: set = set()
        self.shown = {}
        if fine is not None:
            fine.view_level.clear()       # a view not drawn this frame steps coarse planes
        return fine

    def tile(self, ctx, state, view: str, rect, clip, fb_scale=(1.0, 1.0)) -> Tile | None:
        """The fine picture ``view`` draws over its coarse one (None: the coarse level is what
        the screen needs, or nothing finer has arrived yet); asks for the plane it needs."""
        fine = self._fine
        if fine is None:
            return None
        level = wanted_level(fine, view, rect, fb_scale)
        fine.view_level[view] = level
        self.shown[view] = None
        if level >= fine.level:
            return None
        cursor0 = fine.cursor(state)
        key = plane_key(fine, view, level, cursor0, rect, clip)
        if key is None:
            return None
        self._wanted.add(key)
        axis = slices.fixed_axis(view)
        last = self._last_plane.get(view)
        if last is not None and last[0] != int(cursor0[axis]):
            self._direction[view] = 1 if int(cursor0[axis]) > last[0] else -1
        self._last_plane[view] = (int(cursor0[axis]),)
        if key not in self._planes and key not in self._futures:
            preview = self._preview(fine, view, level, cursor0, rect, clip, key)
            if preview is not None:        # read first: a quarter or less of the chunks
                self._submit(preview)
            self._submit(key, self._direction.get(view, 1))
        for k in list(self._futures):      # a preview still on its way stays wanted
            if k.view == view and k.index == cursor0[slices.fixed_axis(view)] >> k.level:
                self._wanted.add(k)
        self._collect()
        got = self._planes.get(key)
        if got is not None and got[0] is None:   # nothing of the level there, or unreadable
            self.shown[view] = Tile(None, (0, 0, 0, 0), level, level)
            return None
        for L in range(level, fine.level):       # the finest level at hand for this plane
            k = key if L == level else plane_key(fine, view, L, cursor0, rect, clip)
            got = None if k is None else self._planes.get(k)
            if got is not None and got[0] is not None:
                self._planes.move_to_end(k)
                thickness = slices.crosshair_thickness(   # the line survives a minified picture
                    picture_size(fine, view, L), (rect[2] * fb_scale[0], rect[3] * fb_scale[1]))
                shown = Tile(self._texture(ctx, state, k, got[0], cursor0, thickness),
                             self._rect(fine, k, got[0], rect), L, level)
                self.shown[view] = shown
                return shown
        self.shown[view] = Tile(None, (0, 0, 0, 0), fine.level, level)   # pending: coarse drawn
        return None

    def _preview(self, fine, view, level, cursor0, rect, clip, key) -> PlaneKey | None:
        """A coarser read of the same plane part to show while a big one (more than
        ``PREVIEW_PIXELS``) is read: ``PREVIEW_LEVELS`` coarser, if finer than the state's and
        not at hand already."""
        rows, cols = key.rows[1] - key.rows[0], key.cols[1] - key.cols[0]
        coarser = level + PREVIEW_LEVELS
        if rows * cols <= PREVIEW_PIXELS or coarser >= fine.level:
            return None
        k = plane_key(fine, view, coarser, cursor0, rect, clip)
        if k is None or k in self._planes or k in self._futures:
            return None
        self._wanted.add(k)
        return k

    def end_frame(self) -> None:
        """After the slice views: drop queued reads no view asked for this frame."""
        if self._fine is not None:
            self._collect(self._wanted)

    @staticmethod
    def _rect(fine, key: PlaneKey, plane, rect):
        rows, cols = picture_size(fine, key.view, key.level)
        r0, c0, image = plane[0], plane[1], plane[2]
        x, y, w, h = rect
        return (x + c0 / cols * w, y + r0 / rows * h, image.shape[1] / cols * w, image.shape[0] / rows * h)

    def _texture(self, ctx, state, key: PlaneKey, plane, cursor0, thickness=(1, 1)):
        """The plane's picture as the coarse one is drawn (cached per view until an input changes);
        ``thickness``: the crosshair's texels (``slices.crosshair_thickness``)."""
        thickness = tuple(int(t) for t in thickness)
        inputs = (key, tuple(int(v) for v in cursor0), state.window, state.level, state.overlay_alpha,
                  state.overlay_outline, state.show_overlay, state.show_crosshair, id(state.lut),
                  state.lut.revision, state.labels_revision, thickness)
        tex = self._tex.get(key.view)
        if tex is not None and self._tex_key.get(key.view) == inputs:
            return tex
        from tagcast.renderer.textures import write_rgba_picture

        img = compose_plane(state, self._fine, key, plane, cursor0, thickness)
        self._tex[key.view] = write_rgba_picture(ctx, tex, img)
        self._tex_key[key.view] = inputs
        return self._tex[key.view]

    def release(self) -> None:
        self.cancel()
        for tex in self._tex.values():
            tex.release()
        self._tex.clear()
        self._tex_key.clear()


def compose_plane(state, fine, key: PlaneKey, plane, cursor0, thickness=(1, 1)) -> np.ndarray:
    """The RGBA picture of a read plane: window/level grey, the label overlay in the state's LUT
    (raw values compacted to the state's table), the crosshair through the level-0 cursor
    (``thickness`` texels wide)."""
    from tagcast.viewer.actions.slices import overlay_table

    r0, c0, image, raw = plane
    grey = slices.window_level(image, state.window, state.level)
    ids = table = None
    if raw is not None and state.labels is not None and state.show_overlay:
        ids = compact(raw, state.labels.values)
        table = overlay_table(state)
    rgba = slices.overlay(grey, ids, table, alpha=state.overlay_alpha, outline=state.overlay_outline)
    if state.show_crosshair:
        # the cursor's level-`key.level` voxel, with a shape that puts picture row/col 0 at the
        # plane part's origin (slices.voxel_to_slice: row = shape[b] - 1 - ijk[b])
        rows, cols = picture_size(fine, key.view, key.level)
        a, b = slices.IN_PLANE[key.view]
        shape = [1, 1, 1]
        shape[a], shape[b] = cols - c0, rows - r0
        slices.draw_crosshair(rgba, key.view, np.asarray(cursor0) >> key.level, shape, thickness)
    return rgba


def _consecutive(keys: list[PlaneKey], key: PlaneKey) -> list[PlaneKey]:
    """The run of consecutive plane indices in ``keys`` that holds ``key`` (planes already at
    hand split a read-ahead: it stops at them)."""
    i = keys.index(key)
    lo = hi = i
    while lo > 0 and keys[lo - 1].index == keys[lo].index - 1:
        lo -= 1
    while hi + 1 < len(keys) and keys[hi + 1].index == keys[hi].index + 1:
        hi += 1
    return keys[lo:hi + 1]
