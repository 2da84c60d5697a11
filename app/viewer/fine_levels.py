"""The finer levels of a multiscale OME-Zarr shown through the brick cache.

When ``tagcast view`` draws a big OME-Zarr through the zoom-following brick cache
(:class:`tagcast.renderer.zoom_cache.ZoomRefinement`), the state (``state.volume`` /
``state.labels``) holds one coarse level only — level 3 of a 4 GB CT.  :class:`FineLevels` is
what the state keeps beside it (``state.multiscale``) so that the slice views, their picking and
the crosshair readout work at the finest level instead:

* the **fine cursor**: the crosshair as a level-0 voxel.  ``state.cursor`` stays the coarse voxel
  that holds it (every other user of the state — the editor, the measuring tools, the 3D
  anchor — keeps working in the coarse grid); whoever moves ``state.cursor`` directly moves the
  fine cursor to the centre of that coarse voxel, :meth:`FineLevels.set_cursor` moves both;
* **voxel reads** at level 0 (:meth:`FineLevels.voxel`): one file chunk of the image and of the
  labels, on the calling thread, cached (scripts, tests) — or, for what a frame shows (the line
  under the mouse, the crosshair readout, a click's object), :meth:`FineLevels.cached_voxel`
  (never reads) and :meth:`FineLevels.request_voxel` (the chunks read on a thread, the newest
  request of each ``channel`` — "hover", "crosshair", "pick" — kept; ``arrived`` counts the
  reads done): no frame waits for the disk.  Measured on a real
  1620×1161×1063 CT (128³ chunks, ``benchmarks.hover_bench``): a crossing read on the UI thread
  held the hover's update 9–22 ms by the machine's load (median wall, up to 57 ms; 7–10 ms of
  CPU, most on zarr's own threads), off it 0.4–0.6 ms — the line says ``reading…`` for that
  voxel until its chunks arrive; :meth:`FineLevels.cached_block_labels` /
  :meth:`FineLevels.request_block` do the same for the level-0 block of a coarse voxel (the 3D
  view's hover names the hit object's voxel in it);
* the readers of every level finer than the state's, which :mod:`tagcast.viewer.fine_slices`
  reads slice planes from in a background thread;
* :func:`edit_refusal`: the editor edits the state's labels, which here are a coarse level of
  finer data that would be saved coarse — so it refuses, in one line that says why.

A level ``L`` voxel ``i`` covers level-0 voxels ``[i·2^L, (i+1)·2^L)`` (the ceil-halving pyramid
``tagcast convert`` writes, which the brick cache checks).
"""

from __future__ import annotations

import threading

import numpy as np

from tagcast.errors import TagcastError

#: decompressed file chunks kept for the voxel readouts (the crosshair's, the hover's): one image
#: chunk and one label chunk of 128³ are 4 + 2 MB; a few of each cover a mouse sweep or a scroll
#: across chunk borders and back
VOXEL_CHUNK_BYTES = 32 << 20
#: voxel values kept besides the chunks (each a few bytes)
RECENT_VOXELS = 64


class FineLevels:
    """Level readers and the level-0 cursor of a brick-cache scene whose state holds ``level``.

    ``image_path``/``labels_path``: the OME-Zarr image and its label image (None: no labels);
    ``volume``/``labels``: the state's coarse Volume and LabelVolume (their values table is the
    one the slice overlays compact to)."""

    def __init__(self, image_path, labels_path, volume, labels, level: int, shapes):
        from tagcast.io.zarr_io import LevelReader, level_shapes_and_affines

        self.image_path, self.labels_path = image_path, labels_path
        self.volume, self.labels = volume, labels
        self.level = int(level)
        self.factor = 1 << self.level
        self.shapes = [np.array(s, int) for s in shapes]     # (x, y, z) per level, finest first
        self.shape0 = self.shapes[0]
        self.coarse_shape = self.shapes[self.level]
        self.affine0 = np.asarray(level_shapes_and_affines(image_path)[0][1], float)
        self.image = [LevelReader(image_path, level=L) for L in range(self.level)]
        self.label_readers = (None if labels_path is None else
                              [LevelReader(labels_path, level=L) for L in range(self.level)])
        self._chunks = _RecentChunks(VOXEL_CHUNK_BYTES)
        self._lock = threading.Lock()            # the chunk cache: the UI thread and the reader
        self._wanted = {}                        # channel -> (key, chunks): the newest of each
        self._reading = False                    # the reader thread is running
        self._reads = threading.Condition()
        #: voxel reads the reader thread finished (the hover's recompute key holds it)
        self.arrived = 0
        self._failed = None                      # (key, why) of the reader's last failure
        self._cursor = None            # (coarse cursor tuple, level-0 cursor) last made
        #: level-0 voxel -> (intensity, label value) of the last few read (the hover, the
        #: crosshair and a click each keep theirs while the reader thread holds the cache)
        self._voxels: dict = {}
        #: a click whose object waits for its voxel's chunks: (level-0 voxel, add) or None
        #: (:func:`tagcast.viewer.actions.slices.finish_pick` selects it when they arrive)
        self.pending_pick = None
        self._block = None             # (coarse voxel, its level-0 block's labels) last read
        #: per slice view, the level it draws (set each frame by fine_slices): a wheel notch
        #: moves one plane of that level
        self.view_level: dict[str, int] = {}

    # ---- the cursor ------------------------------------------------------------------------
    def cursor(self, state) -> np.ndarray:
        """The crosshair's level-0 voxel (x, y, z): the one last set, or the centre of the coarse
        voxel ``state.cursor`` when that was moved directly since."""
        coarse = tuple(int(v) for v in state.cursor)
        if self._cursor is None or self._cursor[0] != coarse:
            fine = np.minimum(np.array(coarse) * self.factor + self.factor // 2, self.shape0 - 1)
            self._cursor = (coarse, fine)
        return self._cursor[1].copy()

    def set_cursor(self, state, fine) -> None:
        """Move the crosshair to level-0 voxel ``fine`` (clamped): ``state.cursor`` becomes the
        coarse voxel holding it."""
        fine = np.clip(np.asarray(fine, float), 0, self.shape0 - 1).astype(int)
        coarse = np.minimum(fine // self.factor, self.coarse_shape - 1)
        state.cursor = coarse
        self._cursor = (tuple(int(v) for v in coarse), fine)

    def step(self, view: str) -> int:
        """Level-0 planes one wheel notch moves in ``view``: one plane of the level it draws."""
        return 1 << int(self.view_level.get(view, self.level))

    # ---- level-0 voxels --------------------------------------------------------------------
    def voxel(self, ijk) -> tuple[float, int | None]:
        """(intensity, label value or None without labels) of level-0 voxel ``ijk``, read from
        the file (one chunk each, cached)."""
        ijk = tuple(int(v) for v in ijk)
        if ijk in self._voxels:
            return self._voxels[ijk]
        if self.level == 0:
            value = float(self.volume.data[ijk])
            label = None if self.labels is None else int(self.labels.values[int(self.labels.ids[ijk])])
            got = (value, label)
        else:
            with self._lock:
                got = self._file_voxel(ijk)
        self._keep(ijk, got)
        return got

    def _keep(self, ijk, got) -> None:
        self._voxels.pop(ijk, None)
        self._voxels[ijk] = got
        while len(self._voxels) > RECENT_VOXELS:
            del self._voxels[next(iter(self._voxels))]     # the oldest out

    def forget_cached(self) -> None:
        """Drop every chunk, voxel and block kept (the file changed under them: an edit written
        back into the OME-Zarr)."""
        with self._lock:
            self._chunks = _RecentChunks(VOXEL_CHUNK_BYTES)
            self._voxels.clear()
            self._block = None

    def _file_voxel(self, ijk) -> tuple[float, int | None]:
        """:meth:`voxel` from the file's chunks (the cache's lock held)."""
        from tagcast.renderer.zoom_cache import _Blocks

        region = tuple(slice(i, i + 1) for i in ijk)
        value = float(_Blocks(self.image[0], self._chunks)[region][0, 0, 0])
        label = (None if self.label_readers is None else
                 int(_Blocks(self.label_readers[0], self._chunks)[region][0, 0, 0]))
        return value, label

    def _readers(self) -> list:
        return [self.image[0]] + ([] if self.label_readers is None else [self.label_readers[0]])

    def cached_voxel(self, ijk) -> tuple[float, int | None] | None:
        """:meth:`voxel` when its chunks are in the cache (no file read), else None — also while
        the reader thread holds the cache (this never waits for it)."""
        ijk = tuple(int(v) for v in ijk)
        if self.level == 0 or ijk in self._voxels:
            return self.voxel(ijk)
        if not self._lock.acquire(blocking=False):
            return None
        try:
            if not all(self._chunks.has(r, _chunk_of(r, ijk)) for r in self._readers()):
                return None
            got = self._file_voxel(ijk)          # every chunk cached: no read
        finally:
            self._lock.release()
        self._keep(ijk, got)
        return got

    def request_voxel(self, ijk, channel: str = "hover") -> None:
        """Read the chunks of level-0 voxel ``ijk`` on the reader thread (started when idle);
        a request made while it reads replaces the same ``channel``'s not started yet — the
        mouse has moved on — and leaves the other channels' (the crosshair's, a click's).
        ``arrived`` counts up when a read is done."""
        ijk = tuple(int(v) for v in ijk)
        self._request(ijk, [(r, _chunk_of(r, ijk)) for r in self._readers()], channel)

    def voxel_or_request(self, ijk, channel: str):
        """:meth:`cached_voxel`, else None after asking the reader thread for its chunks
        (:meth:`request_voxel`; not again after it failed: :meth:`read_failure` says why)."""
        got = self.cached_voxel(ijk)
        if got is None and not self.read_failure(ijk):
            self.request_voxel(ijk, channel)
        return got

    def read_failure(self, ijk) -> str:
        """Why the reader thread could not read voxel ``ijk`` (its last failure), or ""."""
        return self._failure_of(tuple(int(v) for v in ijk))

    # ---- level-0 blocks of coarse voxels ---------------------------------------------------
    def block_region(self, coarse) -> tuple[slice, ...]:
        """The level-0 voxels coarse voxel ``coarse`` covers (clipped at the volume's edge)."""
        lo = np.asarray([int(v) for v in coarse]) * self.factor
        hi = np.minimum(lo + self.factor, self.shape0)
        return tuple(slice(int(a), int(b)) for a, b in zip(lo, hi))

    def cached_block_labels(self, coarse) -> np.ndarray | None:
        """The level-0 label values of the block coarse voxel ``coarse`` covers when its chunks
        are cached (no file read), else None — also while the reader thread holds the cache.
        Needs labels."""
        coarse = tuple(int(v) for v in coarse)
        if self._block is not None and self._block[0] == coarse:
            return self._block[1]
        region = self.block_region(coarse)
        if not self._lock.acquire(blocking=False):
            return None
        try:
            if not all(self._chunks.has(r, c) for r, c in self._block_chunks(region)):
                return None
            from tagcast.renderer.zoom_cache import _Blocks

            got = _Blocks(self.label_readers[0], self._chunks)[region]     # every chunk cached
        finally:
            self._lock.release()
        self._block = (coarse, got)
        return got

    def request_block(self, coarse, channel: str = "hover") -> None:
        """Read the image and label chunks of coarse voxel ``coarse``'s level-0 block on the
        reader thread (as :meth:`request_voxel`: the newest request of ``channel``)."""
        coarse = tuple(int(v) for v in coarse)
        self._request(("block",) + coarse, self._block_chunks(self.block_region(coarse)), channel)

    def block_failure(self, coarse) -> str:
        """Why the reader thread could not read coarse voxel ``coarse``'s block, or ""."""
        return self._failure_of(("block",) + tuple(int(v) for v in coarse))

    def _block_chunks(self, region) -> list:
        """(reader, chunk index) of every level-0 chunk (image and labels) ``region`` meets."""
        out = []
        for r in self._readers():
            ranges = [range(s.start // int(n), -(-s.stop // int(n))) for s, n in zip(region, r.chunks)]
            out += [(r, (i, j, k)) for i in ranges[0] for j in ranges[1] for k in ranges[2]]
        return out

    def _request(self, key, chunks, channel: str) -> None:
        with self._reads:
            self._wanted.pop(channel, None)          # (re-queued last: the others go first)
            self._wanted[channel] = (key, chunks)
            if not self._reading:
                self._reading = True
                threading.Thread(target=self._read_wanted, name="tagcast-voxel-reader",
                                 daemon=True).start()

    def _failure_of(self, key) -> str:
        failed = self._failed
        return failed[1] if failed is not None and failed[0] == key else ""

    @property
    def reading(self) -> bool:
        """Whether the reader thread has a voxel read out."""
        return self._reading

    def wait_reads(self, timeout: float | None = None) -> bool:
        """Until the reader thread has nothing left to read (tests, benchmarks); False on
        timeout."""
        with self._reads:
            return self._reads.wait_for(lambda: not self._reading, timeout)

    def _read_wanted(self) -> None:
        while True:
            with self._reads:
                wanted = self._wanted.pop(next(iter(self._wanted))) if self._wanted else None
                if wanted is None:
                    self._reading = False
                    self._reads.notify_all()
                    return
            key, chunks = wanted
            try:
                with self._lock:
                    for r, index in chunks:
                        self._chunks.get(r, index)
            except TagcastError as err:        # a corrupt chunk: said for this read, not retried
                self._failed = (key, str(err))
            with self._reads:
                self.arrived += 1

    def world(self, ijk) -> np.ndarray:
        """RAS millimetres of level-0 voxel ``ijk``."""
        return (self.affine0 @ np.append(np.asarray(ijk, float), 1.0))[:3]


def _chunk_of(reader, ijk) -> tuple:
    """The index of the file chunk of ``reader`` that holds voxel ``ijk``."""
    return tuple(int(i) // int(n) for i, n in zip(ijk, reader.chunks))


class _RecentChunks:
    """The level-0 chunks the voxel reads keep (a :class:`~tagcast.renderer.zoom_cache.
    ChunkCache`: least recently used out past its bytes), and whether one is held."""

    def __init__(self, max_bytes: int):
        from tagcast.renderer.zoom_cache import ChunkCache

        self._cache = ChunkCache(max_bytes)

    @property
    def reads(self) -> int:
        return self._cache.reads

    def get(self, reader, index) -> np.ndarray:
        return self._cache.get(reader, index)

    def has(self, reader, index) -> bool:
        return (id(reader), tuple(index)) in self._cache._chunks


def for_opened(opened) -> FineLevels | None:
    """The :class:`FineLevels` of an :class:`~tagcast.scene_open.OpenedScene` drawn through the
    brick cache at a level coarser than 0 (None otherwise, or when its levels are not the
    ceil-halving pyramid)."""
    from tagcast.renderer.zoom_cache import ZoomRefinement

    ref = getattr(opened, "refinement", None)
    if not isinstance(ref, ZoomRefinement):
        return None
    from tagcast.io.zarr_io import level_shapes_and_affines

    shapes = [tuple(int(n) for n in s) for s, _ in level_shapes_and_affines(ref.image_path)]
    here = tuple(int(n) for n in opened.volume.data.shape[:3])
    if here not in shapes or shapes.index(here) == 0:
        return None
    level = shapes.index(here)
    s0 = np.array(shapes[0])
    for L in range(level + 1):
        if tuple(-(-s0 // (1 << L))) != shapes[L]:
            return None
    return FineLevels(ref.image_path, ref.labels_path, opened.volume, opened.labels, level, shapes)


def fine_levels(state) -> FineLevels | None:
    """The state's :class:`FineLevels` while it still shows the scene they were made for."""
    fine = getattr(state, "multiscale", None)
    if fine is not None and fine.volume is not state.volume:
        state.multiscale = fine = None      # another scene: its readers and chunks go
    return fine


def edit_refusal(state) -> str | None:
    """Why the editor must not change the labels here (one line), or None where it may: the
    state holds a coarse level of a bigger OME-Zarr drawn through the brick cache, and an edit
    there would change (and save) the coarse level, not the data on screen at level 0."""
    fine = fine_levels(state)
    if fine is None:   # a scene's labels file shown at a coarser level, no brick cache: refused too
        from tagcast.viewer.coarse_labels import refusal

        return refusal(state)
    from tagcast.model.pyramid import texture_bytes

    here = "×".join(str(n) for n in fine.coarse_shape)
    full = "×".join(str(n) for n in fine.shape0)
    ids = None if state.labels is None else state.labels.ids.dtype
    # --no-brick-cache edits level 0 only (a coarser level is refused: viewer.coarse_labels)
    need_mb = -(-texture_bytes(fine.shape0, ids_dtype=ids, normals=True) // 2 ** 20)
    return (f"editing is off in the brick-cache view: its labels are level {fine.level} ({here}) of "
            f"a {full} OME-Zarr, so an edit would be coarse; edit a level-0 box with 'Edit region "
            f"here' (Edit tab), or view it with --no-brick-cache --gpu-budget {need_mb} or more, "
            "where level 0 fits whole")


def check_editable(state) -> None:
    """Raise the :func:`edit_refusal` as a TagcastError (the editor's popup shows it)."""
    why = edit_refusal(state)
    if why is not None:
        raise TagcastError(why)
