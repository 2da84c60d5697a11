"""Coarse-first refinement of a multiscale (OME-Zarr) volume within a GPU budget.

The viewer draws the coarsest quick level at once, then refines towards the *target*: the finest
stored level whose textures (with the coarse level's, which are resident while the target's are
allocated) fit the GPU budget (:func:`plan_refinement`).  The shader is not changed: the
renderer's textures are re-allocated at the target shape and *pre-filled* with the coarse level
upsampled by voxel replication — labels are replicated, never averaged, so no ID is invented and
every brick's occupancy is a (slightly dilated) version of the truth.  Then the target level is
read from the file block by block (blocks aligned with the file's chunks, so each chunk is
decompressed once) in a background thread, and the main (GL) thread writes each block it
receives over the pre-filled texels (intensity, IDs; the brick occupancy and the membership
normals of the touched bricks are patched by the renderer's region upload).  Blocks are asked for
near-to-far from the eye, those holding an in-focus ID first (by the renderer's current brick
occupancy); a camera move or a focus change re-orders the blocks not yet read.

When the last block is in, the intensity texture is written once more with the level's exact
value range (it was normalised with the coarse level's range so far), after which the renderer
holds exactly what ``set_volume`` of the target level would upload: the picture is
pixel-identical to a fresh render at that level (tested).  A volume that fits the budget at full
resolution never comes here.

Anchors: neuroglancer's chunked multiscale volumes (coarse chunks first, visible chunks
near-to-far, re-prioritised when the view moves), BigVolumeViewer's GPU tile cache with a
budget.  Both sample several levels per ray from a cache atlas; replacing the coarse texels in
place keeps tagcast's one-texture shader and its exact sampling rules.
"""

from __future__ import annotations

import queue
import threading
import time
from dataclasses import dataclass, replace

import numpy as np

from tagcast.errors import TagcastError
from tagcast.wording import count, noun

#: the first level shown is the finest with at most this many voxels (8 M: uploaded, occupancy
#: and normals built in well under a second on llvmpipe)
QUICK_VOXELS = 1 << 23
#: refinement blocks are the file's chunks, or this many voxels per axis when chunks are odd
DEFAULT_BLOCK = 64
#: main-thread time per frame spent writing received blocks into the textures
APPLY_MS = 25.0


@dataclass(frozen=True)
class RefinePlan:
    """Which stored levels the viewer shows: ``coarse`` at once, ``target`` in the end.

    ``shapes`` are (x, y, z) per stored level, finest first; ``budget_bytes`` the GPU budget.
    """

    coarse: int
    target: int
    shapes: tuple
    budget_bytes: int

    @property
    def refines(self) -> bool:
        """True when the coarse level is not already the target."""
        return self.coarse != self.target


def plan_refinement(shapes, budget_bytes: int, *, ids_dtype=np.uint8, normals: bool = True,
                    max_3d: int = 2048, quick_voxels: int = QUICK_VOXELS) -> RefinePlan:
    """The coarse and target levels of a multiscale image of level ``shapes`` (finest first).

    The target is the finest level whose textures plus the coarse level's fit ``budget_bytes``
    (both are resident while the target's textures are allocated) and whose axes fit
    ``max_3d``; the coarse level is the finest with at most ``quick_voxels`` voxels, never
    finer than the target.  ``ids_dtype`` None: an image without labels.
    Raises TagcastError when no level fits.
    """
    from tagcast.model.pyramid import texture_bytes

    shapes = tuple(tuple(int(n) for n in s) for s in shapes)
    if not shapes:
        raise TagcastError("the image has no resolution levels")

    def nbytes(i):
        return texture_bytes(shapes[i], ids_dtype=ids_dtype, normals=normals and ids_dtype is not None)

    def coarse_for(target):
        quick = [i for i in range(target, len(shapes)) if np.prod(shapes[i], dtype=np.int64) <= quick_voxels]
        return quick[0] if quick else len(shapes) - 1

    for target in range(len(shapes)):
        coarse = coarse_for(target)
        total = nbytes(target) + (nbytes(coarse) if coarse != target else 0)
        if max(shapes[target]) <= max_3d and total <= budget_bytes:
            return RefinePlan(coarse, target, shapes, int(budget_bytes))
    last = len(shapes) - 1
    raise TagcastError(f"even the coarsest level ({'×'.join(map(str, shapes[last]))}) needs "
                       f"{nbytes(last) / 2**20:.1f} MB of GPU textures, more than the budget of "
                       f"{budget_bytes / 2**20:.1f} MB; raise --gpu-budget")


# ---- blocks and their order ------------------------------------------------------------------------
def block_size(chunks, brick: int = 16) -> tuple[int, int, int]:
    """Refinement block per axis: the file's chunk when it is 16…256 voxels, else 64."""
    return tuple(int(c) if 16 <= int(c) <= 256 else DEFAULT_BLOCK for c in chunks)


def block_boxes(shape, block) -> np.ndarray:
    """(n, 6) int64 boxes ``x0, x1, y0, y1, z0, z1`` tiling ``shape`` with ``block``-sized blocks
    (x fastest)."""
    edges = [np.arange(0, int(n), int(b)) for n, b in zip(shape, block)]
    gz, gy, gx = np.meshgrid(edges[2], edges[1], edges[0], indexing="ij")
    lo = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1)
    hi = np.minimum(lo + np.asarray(block), np.asarray(shape))
    return np.stack([lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1], lo[:, 2], hi[:, 2]], axis=1).astype(np.int64)


def box_slices(box) -> tuple[slice, slice, slice]:
    """A box row as (x, y, z) slices."""
    return tuple(slice(int(box[2 * a]), int(box[2 * a + 1])) for a in range(3))


def visible_blocks(boxes: np.ndarray, brick_vis: np.ndarray | None, brick: int) -> np.ndarray:
    """Per block: True when one of its bricks is visible in ``brick_vis`` (None: all are)."""
    if brick_vis is None:
        return np.ones(len(boxes), bool)
    vis = np.asarray(brick_vis) != 0
    out = np.zeros(len(boxes), bool)
    for i, b in enumerate(boxes):
        out[i] = vis[b[0] // brick:-(-b[1] // brick), b[2] // brick:-(-b[3] // brick),
                     b[4] // brick:-(-b[5] // brick)].any()
    return out


def near_to_far(boxes: np.ndarray, affine, eye_mm, visible: np.ndarray) -> np.ndarray:
    """Block indices: the visible ones nearest the eye first, then the others near-to-far."""
    centres = np.stack([(boxes[:, 0] + boxes[:, 1] - 1) / 2, (boxes[:, 2] + boxes[:, 3] - 1) / 2,
                        (boxes[:, 4] + boxes[:, 5] - 1) / 2, np.ones(len(boxes))], axis=1)
    world = centres @ np.asarray(affine, float).T
    dist = np.linalg.norm(world[:, :3] - np.asarray(eye_mm, float)[None, :3], axis=1)
    return np.lexsort((dist, ~np.asarray(visible, bool)))


# ---- pre-filling the target from the coarse level -------------------------------------------------
def upsample_nearest(coarse: np.ndarray, factor: int, shape, *, order: str = "F") -> np.ndarray:
    """``coarse`` replicated ``factor``× per axis and cropped to ``shape``: voxel i of the finer
    level takes coarse voxel i // factor, the block that covers it (ceil-halving levels).

    ``order`` "F" (the default) gives what a mapped NIfTI or a read OME-Zarr level is: its
    (z, y, x) transpose is C-contiguous, which the renderer's slab upload walks fastest (at
    250 M voxels the intensity upload took 15 s from a C-ordered array, 3 s from this).  The
    labels want "C": the region patch of the membership normals copies a non-C-ordered ID
    array whole for every block."""
    nx, ny, nz = (int(n) for n in shape)
    ix = (np.arange(nx) // factor)[:, None, None]
    iy = (np.arange(ny) // factor)[None, :, None]
    out = np.empty((nx, ny, nz), np.asarray(coarse).dtype, order=order)
    if order == "F":
        step = max(1, (1 << 24) // max(nx * ny, 1))
        for z0 in range(0, nz, step):   # slab by slab: no index array the size of the volume
            iz = (np.arange(z0, min(z0 + step, nz)) // factor)[None, None, :]
            out[:, :, z0:z0 + step] = coarse[ix, iy, iz]
        return out
    iz = (np.arange(nz) // factor)[None, None, :]
    step = max(1, (1 << 24) // max(ny * nz, 1))
    for x0 in range(0, nx, step):
        out[x0:x0 + step] = coarse[ix[x0:x0 + step], iy, iz]
    return out


def label_values(coarse_values, image_label) -> np.ndarray:
    """The file label values the target level may hold: the coarse level's and those listed in
    the image's NGFF ``image-label`` metadata (sorted, 0 first)."""
    values = {int(v) for v in np.asarray(coarse_values)} | {0}
    if isinstance(image_label, dict):
        for key in ("colors", "properties"):
            for row in image_label.get(key) or []:
                try:
                    values.add(int(row["label-value"]))
                except (KeyError, TypeError, ValueError):
                    continue
    return np.array(sorted(values), np.int64)


def compact_block(block: np.ndarray, values: np.ndarray, dtype) -> tuple[np.ndarray, int]:
    """File label values → compact IDs of ``values``; returns (ids, voxels of unknown values),
    unknown values becoming 0 (the caller says so)."""
    idx = np.searchsorted(values, block)
    idx = np.minimum(idx, len(values) - 1)
    bad = values[idx] != block
    idx[bad] = 0
    return idx.astype(dtype), int(bad.sum())


class ArrayLevel:
    """Labels held in memory, read block by block as a :class:`tagcast.io.zarr_io.LevelReader`
    reads a stored level: the target level's labels of a refinement whose labels exist at one
    resolution only (a saved scene's ``.seg.nrrd`` beside an OME-Zarr image).  ``read`` gives
    file label values; ``image_label`` lists every value (the target level's compaction table)."""

    def __init__(self, labels):
        self.labels = labels
        self.shape = tuple(int(n) for n in labels.ids.shape)
        self.image_label = {"colors": [{"label-value": int(v)} for v in labels.values[1:]]}
        self.blocks_read = 0

    def read(self, region) -> np.ndarray:
        """The file label values of the (x, y, z) block at ``region``."""
        self.blocks_read += 1
        return np.asarray(self.labels.values)[np.asarray(self.labels.ids[tuple(region)])]


# ---- the refinement ---------------------------------------------------------------------------------
class Refinement:
    """Refines a renderer from the coarse level of ``plan`` to its target level.

    Construct with the coarse level already shown (``coarse_volume``/``coarse_labels``, as the
    viewer's state holds them); call :meth:`pump` once per frame from the GL thread — it starts
    the reader thread, stages the pre-filled target over frames (the coarse level drawing
    meanwhile), writes received blocks within the frame's budget, and finishes.  :meth:`reorder` re-sorts the blocks not read yet (the
    viewer calls it when the camera or the focus changed), :meth:`cancel` stops the reader
    (closing the viewer, a new scene, a label edit).  ``revision`` grows with every change of
    what the renderer holds; ``done`` is True once it holds the whole target level.
    """

    def __init__(self, image_path, labels_path, plan: RefinePlan, coarse_volume, coarse_labels=None,
                 *, block=None, apply_ms: float = APPLY_MS, queue_blocks: int = 8,
                 label_reader=None, label_metadata: dict | None = None):
        """``label_reader``: where the target level's labels come from instead of
        ``labels_path`` (an :class:`ArrayLevel`: labels held in memory); ``label_metadata``:
        entries added to the target labels' metadata (a saved scene's full-resolution seeds)."""
        from tagcast.io.zarr_io import LevelReader

        if not plan.refines:
            raise TagcastError("nothing to refine: the coarse level is the target level")
        self.plan = plan
        self.apply_ms = float(apply_ms)
        self.reader = LevelReader(image_path, level=plan.target)
        self.label_reader = label_reader if label_reader is not None else (
            None if labels_path is None else LevelReader(labels_path, level=plan.target))
        self.label_metadata = dict(label_metadata or {})
        shape = self.reader.shape
        if self.label_reader is not None and self.label_reader.shape != shape:
            raise TagcastError(f"level {plan.target} of the labels is "
                               f"{'×'.join(map(str, self.label_reader.shape))} but the image's is "
                               f"{'×'.join(map(str, shape))}", path=labels_path)
        self.shape = shape
        self.factor = 2 ** (plan.coarse - plan.target)
        from tagcast.model.pyramid import level_shape

        if level_shape(shape, plan.coarse - plan.target) != tuple(coarse_volume.data.shape):
            raise TagcastError(f"level {plan.coarse} is {'×'.join(map(str, coarse_volume.data.shape))}, "
                               f"not the halving of level {plan.target} "
                               f"({'×'.join(map(str, shape))}); the pyramid is inconsistent — "
                               "rewrite it (tagcast convert)", path=image_path)
        self.coarse_volume, self.coarse_labels = coarse_volume, coarse_labels
        self.boxes = block_boxes(shape, block or block_size(self.reader.chunks))
        n = len(self.boxes)
        self.resident = np.zeros(n, bool)
        self.visible = np.ones(n, bool)
        self._taken = np.zeros(n, bool)
        self._order = list(range(n))
        self._lock = threading.Lock()
        self._queue: queue.Queue = queue.Queue(maxsize=max(1, int(queue_blocks)))
        self._cancel = threading.Event()
        self._thread: threading.Thread | None = None
        self.volume = None        # the target Volume / LabelVolume (arrays filled as blocks come)
        self.labels = None
        self.uploaded = False     # the renderer holds the target-shaped textures
        self._stage = None        # the target-shaped textures being filled (a StagedVolume)
        self._final = None        # the exact-range intensity being filled, when the budget allows
        self.done = False
        self.error: str | None = None
        self.warning: str | None = None
        self.revision = 0
        self._unknown = 0
        #: what the file's metadata made the reader assume or notice (absent chunks …)
        self.notes = [w for w in self.reader.warnings if "absent" in w]

    # ---- state -----------------------------------------------------------------------------------
    @property
    def active(self) -> bool:
        """True while there is still work (not done, not stopped)."""
        return not self.done and self.error is None and not self._cancel.is_set()

    @property
    def staging(self) -> str | None:
        """What is being filled slab by slab over frames: ``"target"`` (the pre-filled target
        level, the coarse one drawing meanwhile), ``"exact range"`` (the final intensity), None."""
        if self._stage is not None:
            return "target"
        return "exact range" if self._final is not None else None

    def progress(self) -> tuple[int, int]:
        """(resident visible blocks, visible blocks)."""
        return int((self.resident & self.visible).sum()), int(self.visible.sum())

    def status_text(self) -> str:
        """The viewer's indicator, e.g. ``level 2 -> 1 of 0-3, 62 % of visible bricks`` (ASCII: the
        viewer's font has no dashes or arrows)."""
        top = len(self.plan.shapes) - 1
        if self.done:
            what = "full resolution" if self.plan.target == 0 else "the finest that fits the GPU budget"
            return f"level {self.plan.target} of 0-{top} ({what})"
        have, want = self.progress()
        pct = 100.0 * have / want if want else 100.0
        shown = self.plan.coarse if not self.uploaded else f"{self.plan.coarse} -> {self.plan.target}"
        text = f"level {shown} of 0-{top}, {pct:.0f} % of visible bricks"
        if self.error:
            text += ", stopped"
        return text

    # ---- the reader thread ----------------------------------------------------------------------
    def start(self) -> None:
        """Start reading (idempotent)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._read_loop, name="tagcast-refine", daemon=True)
            self._thread.start()

    def _next_block(self) -> int | None:
        with self._lock:
            for i in self._order:
                if not self._taken[i]:
                    self._taken[i] = True
                    return i
        return None

    def _put(self, item) -> bool:
        while not self._cancel.is_set():
            try:
                self._queue.put(item, timeout=0.05)
                return True
            except queue.Full:
                continue
        return False

    def _read_loop(self) -> None:
        try:
            if not self._put(("prefill", self._prefill())):
                return
            while not self._cancel.is_set():
                i = self._next_block()
                if i is None:
                    break
                region = box_slices(self.boxes[i])
                data = self.reader.read(region)
                ids = None if self.label_reader is None else self.label_reader.read(region)
                if not self._put(("block", (i, data, ids))):
                    return
        except TagcastError as err:
            self._put(("error", str(err)))
        except Exception as err:  # noqa: BLE001 - reported in the viewer, never a crash
            self._put(("error", f"refinement failed ({type(err).__name__}: {err})"))

    def _prefill(self):
        """The target-level Volume and LabelVolume, their arrays the coarse level replicated."""
        vol = self.coarse_volume
        data = upsample_nearest(vol.data, self.factor, self.shape)
        spacing = tuple(float(v) for v in np.sqrt((np.asarray(self.reader.affine)[:3, :3] ** 2).sum(axis=0)))
        meta = dict(vol.metadata, zarr_level=self.plan.target)
        target = replace(vol, data=data, spacing=spacing, affine=np.asarray(self.reader.affine, float),
                         metadata=meta)
        target.forget_value_range()
        target.value_range()   # cached for set_volume: one pass less on the GL thread
        labels = occupancy = cells = None
        if self.coarse_labels is not None:
            lab = self.coarse_labels
            values = label_values(lab.values, self.label_reader.image_label)
            dtype = np.uint8 if len(values) <= 256 else np.uint16
            remap = np.searchsorted(values, lab.values).astype(dtype)
            ids = upsample_nearest(remap[np.asarray(lab.ids)], self.factor, self.shape, order="C")
            labels = replace(lab, ids=ids, values=values, affine=target.affine, spacing=spacing,
                             metadata=dict(lab.metadata, zarr_level=self.plan.target,
                                           **self.label_metadata))
            occupancy, cells = _label_tables(labels)
        return target, labels, occupancy, cells

    # ---- the GL side ---------------------------------------------------------------------------------
    def reorder(self, renderer, camera, lut=None) -> None:
        """Re-sort the blocks not read yet: visible (by ``renderer``'s brick occupancy and
        ``lut``'s focus) near-to-far from ``camera``'s eye, then the rest."""
        if self.volume is None:
            return
        brick_vis = None
        occ = getattr(renderer, "_occupancy", None)
        if self.labels is not None and lut is not None and occ is not None and renderer.labels is self.labels:
            brick_vis = occ.visibility(lut.focus_array(self.labels.values))
        self.visible = visible_blocks(self.boxes, brick_vis, int(getattr(renderer, "brick_size", 16)))
        order = near_to_far(self.boxes, self.volume.affine, camera.eye(), self.visible)
        with self._lock:
            self._order = [int(i) for i in order]

    def pump(self, renderer, camera=None, lut=None, *, apply_ms: float | None = None,
             normals: bool = False) -> bool:
        """One frame's refinement work on the GL thread; True when the renderer changed.

        Received blocks are written (and the target's textures staged, see
        :meth:`~tagcast.renderer.renderer.VolumeRenderer.stage_volume`) for up to ``apply_ms``
        (default: the constructor's); the viewer passes its last frame's render time, so this
        never takes much more of a frame than drawing it does (on llvmpipe a full-quality frame
        of a big level takes a second).  ``normals``: the frame draws shaded membership normals —
        each block's normals are then rebuilt here, inside this budget, not by the next draw
        (whose longer time would have grown the next budget, and so on: frames of 2-3 s)."""
        if not self.active:
            return False
        self.start()
        changed = False
        ms = self.apply_ms if apply_ms is None else max(float(apply_ms), self.apply_ms)
        t_end = time.perf_counter() + ms / 1000.0
        if self._stage is not None:   # the pre-filled level, slab by slab, the coarse one drawing
            if not self._stage.step(ms):
                return False
            self._commit_prefill(renderer, camera, lut)
            changed = True
        while self.active and self._stage is None:
            if changed and time.perf_counter() >= t_end:   # the staging's commit spent it
                break
            timeout = 0.0 if changed else 0.002
            try:
                kind, payload = self._queue.get(timeout=timeout) if timeout else self._queue.get_nowait()
            except queue.Empty:
                break
            if kind == "error":
                self.error = payload
                break
            if kind == "prefill":
                self._stage_prefill(renderer, *payload)
                if not self._stage.step(max(0.0, 1000.0 * (t_end - time.perf_counter()))):
                    break
                self._commit_prefill(renderer, camera, lut)
            else:
                self._apply_block(renderer, *payload)
                if normals:
                    renderer._sync_normals()
            changed = True
            if time.perf_counter() >= t_end:
                break
        if self.uploaded and not self.done and self.resident.all():
            changed = self._finish(renderer, max(0.0, 1000.0 * (t_end - time.perf_counter()))) or changed
        if changed:
            self.revision += 1
        return changed

    def _stage_prefill(self, renderer, volume, labels, occupancy=None, cells=None) -> None:
        """Begin filling the target-shaped textures (the coarse level keeps drawing): normalised
        with the replicated coarse level's value range for now (texels outside it clip until the
        last block is in; then the exact range is written, see _finish), with a zero normal
        texture: a full membership-normal build of the pre-filled level on the GL thread took
        22 s at 250 M voxels on llvmpipe; every block's region upload marks its normals (grown
        by the kernel's reach) for rebuilding, so once the last block is in every texel holds
        the true normal, and until then unrefined parts are lit without a gradient (flat)."""
        self.volume, self.labels = volume, labels
        self._stage = renderer.stage_volume(volume, labels, occupancy=occupancy, cells=cells,
                                            zero_normals=labels is not None)

    def _commit_prefill(self, renderer, camera, lut) -> None:
        self._stage.commit()
        self._stage = None
        self.uploaded = True
        if camera is not None:
            self.reorder(renderer, camera, lut)

    def _apply_block(self, renderer, i, data, ids) -> None:
        region = box_slices(self.boxes[i])
        self.volume.data[region] = data
        _write_intensity_block(renderer, data, region)
        if ids is not None and self.labels is not None:
            compact, unknown = compact_block(ids, self.labels.values, self.labels.ids.dtype)
            self._unknown += unknown
            self.labels.ids[region] = compact
            renderer.set_labels(self.labels, region)
        self.resident[i] = True

    def _finish(self, renderer, ms: float) -> bool:
        """Every block is in: the intensity once more with the level's own value range, so the
        renderer holds exactly what ``set_volume`` of the target level uploads.  Staged over
        frames (``ms`` per call) when a second intensity texture fits the budget beside the
        target's textures; else in this call, the old texture released first.  True when the
        renderer changed."""
        if self._final is None:
            self.volume.forget_value_range()
            spare = self.plan.budget_bytes - renderer.textures.gpu_bytes()
            if 2 * int(np.prod(self.shape, dtype=np.int64)) <= spare:
                self._final = renderer.stage_volume(self.volume)
            else:
                old = renderer.textures.tex.pop("intensity", None)
                if old is not None:   # released first: two intensity textures do not fit
                    old.release()
                renderer.set_volume(self.volume)
                self._done()
                return True
        if not self._final.step(ms):
            return False
        self._final.commit()
        self._final = None
        self._done()
        return True

    def _done(self) -> None:
        if self._unknown:
            n = self._unknown
            self.warning = (f"{count(n, 'voxel')} of level {self.plan.target} "
                            f"{noun(n, 'holds', 'hold')} label values that neither the coarse "
                            "level nor the image-label metadata lists; "
                            f"{noun(n, 'it is', 'they are')} shown as background")
        self.done = True

    def cancel(self, timeout: float = 5.0) -> None:
        """Stop the reader thread and wait for it (the renderer keeps what it has; textures
        still being filled are released — call it on the GL thread)."""
        self._cancel.set()
        for staged in (self._stage, self._final):
            if staged is not None:
                staged.discard()
        self._stage = self._final = None
        t = self._thread
        if t is not None and t.is_alive():
            t.join(timeout)

    @property
    def reader_started(self) -> bool:
        """True once :meth:`start` ran."""
        return self._thread is not None

    @property
    def reader_alive(self) -> bool:
        """True while the reader thread runs."""
        return self._thread is not None and self._thread.is_alive()


def _write_intensity_block(renderer, data: np.ndarray, region) -> None:
    """Write an (x, y, z) intensity block into the renderer's intensity texture, normalised with
    the range the texture was uploaded with (the renderer's own upload has no region form)."""
    from tagcast.renderer.textures import _normalise_u16

    lo, hi = renderer._range
    span = (hi - lo) if hi > lo else 1.0
    zyx = np.ascontiguousarray(np.asarray(data).transpose(2, 1, 0))
    out = np.empty(zyx.shape, np.uint16)
    _normalise_u16(zyx, np.float32(lo), np.float32(65535.0 / span), out)
    x, y, z = (s.start for s in region)
    w, h, d = data.shape
    renderer.textures.tex["intensity"].write(out, viewport=(x, y, z, w, h, d), alignment=1)
    renderer.textures._count("intensity", out.nbytes)
    renderer._intensity_ranges = None   # per-brick ranges are rebuilt when next needed


def _label_tables(labels, brick: int = 16):
    """The brick occupancy and skip cells the renderer (default brick size) builds for
    ``labels``: built here, on the reader thread, not in the GL thread's frames (0.8 s at 31 M
    voxels); the staged upload builds them itself when its renderer's sizes differ."""
    from tagcast.renderer.bricks import BrickOccupancy
    from tagcast.renderer.skip_cells import SkipCells, skip_cell_size

    ids = labels.ids
    # one pass over the labels for both where the scan can collect the occupancy (< 64 IDs)
    cells = SkipCells(ids, skip_cell_size(ids.shape, brick), n_ids=labels.n_ids, brick=brick)
    occ = cells.brick_occupancy(brick)
    return (occ if occ is not None else BrickOccupancy(ids, brick, n_ids=labels.n_ids)), cells
