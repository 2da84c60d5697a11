"""The edit region: editing a brick-cache scene at full resolution, one box at a time.

A big OME-Zarr drawn through the brick cache holds a coarse level in the state (level 3 of a
4 GB CT), so the editor refuses to edit it (:func:`tagcast.viewer.fine_levels.edit_refusal`).
As 3D Slicer users crop a region of interest (and as Paintera paints into an in-memory canvas
that it commits to the dataset and its mipmaps), the user picks a box — around the crosshair,
or around an object with a margin — and :func:`enter_region` reads it at **level 0** from the
file into an ordinary in-memory scene: every Edit-tab tool (paint, erase, grow and the live
re-grow, threshold, fill between slices, …) then works on it as on any volume, with undo.
:func:`leave_region` writes the box's labels back into the OME-Zarr's label image — level 0,
the coarser levels the 3D view draws rebuilt where the box touches them, new objects' names and
colours in its ``image-label`` metadata (:mod:`tagcast.io.zarr_edit`) — and shows the
brick-cache scene again (re-opened from the file, so every level reads the edit), with the
camera and the level-0 crosshair where they were.  ``write=False`` leaves without writing;
:func:`undo_accept` puts the last accepted box back as it was entered.  The Edit tab reads the
box on a thread (:func:`start_enter` / :func:`finish_enter`: the window draws on meanwhile).

A region must fit: its textures the GPU budget (the region is drawn whole, at level 0) and its
editing (image, IDs, seed layer, the grower's working arrays: :data:`EDIT_BYTES_PER_VOXEL`) half
the memory available; a box that does not is refused in one line that names the largest edge
that would.  A volume without a label image gets an empty one (``IMAGE/labels/labels``) on the
first write.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tagcast.errors import TagcastError

#: the region's default edge in level-0 voxels (clipped to the volume): 192³ = 7 M voxels reads
#: a few 128³ chunks and grows in seconds
REGION_EDGE = 192

#: bytes of memory per region voxel while it is edited: the image as stored (2), IDs (1–2), the
#: seed layer (int32: 4), the grow preview and undo blocks and the grower's working arrays.
#: Measured (benchmarks.edit_region_bench, 1 GB CT, a 256³ box, no labels): the process peak
#: rose 994 MB over the plain read of the box for enter + seeds + grow + Accept + write back =
#: 59 B a voxel (the grow alone 36)
EDIT_BYTES_PER_VOXEL = 64

#: margin around an object's bounding box when the region is made from an object (mm)
OBJECT_MARGIN_MM = 10.0


@dataclass
class Parent:
    """What the brick-cache scene needs to come back when the region is left."""

    image_path: Path
    labels_path: Path | None      # None: no label image yet (made on the first write)
    budget_mb: float | None
    camera: object
    cursor0: np.ndarray           # the level-0 crosshair
    lut: object
    level: int                    # the coarse level the state held
    counts0: dict                 # {file label value: estimated level-0 voxels} (the ranks)
    shape0: tuple


@dataclass
class EditRegion:
    """The box being edited (level-0 slices, x, y, z), its labels as read, and its parent."""

    parent: Parent
    box: tuple
    before: np.ndarray            # file label values of the box as the file holds them
    volume: object = None         # the region's Volume (the state shows the region while it is this)
    written: int = 0              # write-backs done
    accepting: object = None      # the PendingAccept writing it now, or None
    left: bool = False            # left after a write-back: Undo Accept region may put it back

    @property
    def shape(self) -> tuple:
        return tuple(s.stop - s.start for s in self.box)

    def describe(self) -> str:
        """One line: which box of which file, at which level."""
        ranges = ", ".join(f"{a} {s.start}–{s.stop - 1}" for a, s in zip("xyz", self.box))
        return (f"editing region {_fmt(self.shape)} of {_fmt(self.parent.shape0)} at level 0 "
                f"({ranges}) of {self.parent.image_path.name}")


def _fmt(shape) -> str:
    return "×".join(str(int(n)) for n in shape)


def active(state) -> EditRegion | None:
    """The region the state is editing, or None (also once another scene was opened)."""
    region = state.edit_region
    if region is None or region.left:
        return None
    if region.volume is not state.volume:
        state.edit_region = None
        return None
    return region


def last_accepted(state) -> EditRegion | None:
    """The region last accepted into this brick-cache scene (Undo Accept region puts the box's
    labels and seeds back as they were when it was entered), or None."""
    from tagcast.viewer.fine_levels import fine_levels

    region = state.edit_region
    fine = fine_levels(state)
    if region is None or not region.left or fine is None \
            or Path(fine.image_path) != region.parent.image_path:
        return None
    return region


# ---- which box ------------------------------------------------------------------------------
def box_around(center, edge, shape0) -> tuple[slice, ...]:
    """A box of ``edge`` level-0 voxels a side centred on ``center``, shifted to lie inside a
    volume of ``shape0`` (clipped where the volume is smaller)."""
    edges = np.atleast_1d(np.asarray(edge, int))
    edges = np.broadcast_to(edges, (3,))
    out = []
    for c, e, n in zip(center, edges, shape0):
        e = int(min(max(int(e), 1), int(n)))
        lo = int(min(max(int(c) - e // 2, 0), int(n) - e))
        out.append(slice(lo, lo + e))
    return tuple(out)


def object_box(state, value: int, margin_mm: float = OBJECT_MARGIN_MM) -> tuple[slice, ...]:
    """The level-0 box of object ``value`` (from the coarse level's voxels, each 2^L level-0
    voxels a side) grown by ``margin_mm`` on every side, clipped to the volume."""
    from tagcast.viewer.fine_levels import fine_levels

    fine = fine_levels(state)
    lab = state.labels
    hits = np.flatnonzero(lab.values == int(value)) if lab is not None else []
    if not len(hits):
        raise TagcastError(f"object {value} has no voxels in this view; put the crosshair on it "
                           "and use Edit region here instead")
    where = np.nonzero(lab.ids == hits[0])
    spacing0 = np.linalg.norm(fine.affine0[:3, :3], axis=0)
    margin = np.ceil(float(margin_mm) / spacing0).astype(int)
    lo = np.array([w.min() for w in where]) * fine.factor - margin
    hi = (np.array([w.max() for w in where]) + 1) * fine.factor + margin
    lo, hi = np.maximum(lo, 0), np.minimum(hi, fine.shape0)
    return tuple(slice(int(a), int(b)) for a, b in zip(lo, hi))


# ---- what fits ------------------------------------------------------------------------------
def memory_budget() -> int:
    """Bytes a region may take to edit: half the memory the system has available now."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024 // 2
    except OSError:
        pass
    return 2 << 30


def _texture_bytes(shape, n_values: int) -> int:
    from tagcast.model.pyramid import texture_bytes

    return texture_bytes(shape, ids_dtype=np.uint8 if n_values <= 256 else np.uint16, normals=True)


def fit_refusal(state, box) -> str | None:
    """Why a region of ``box`` cannot be edited here (one line that names the largest edge that
    would fit), or None."""
    from tagcast.scene_open import gpu_budget
    from tagcast.viewer.fine_levels import fine_levels

    shape = tuple(s.stop - s.start for s in box)
    n_values = 256 if state.labels is None else len(state.labels.values) + 16
    gpu = gpu_budget(None, state.gpu_budget_mb)
    memory = memory_budget()
    voxels = int(np.prod(shape))
    need_gpu, need_mem = _texture_bytes(shape, n_values), voxels * EDIT_BYTES_PER_VOXEL
    if need_gpu <= gpu and need_mem <= memory:
        return None
    # the edge Edit region here can take: a cube of it in the volume, not one clipped to this box
    # (an object's flat box named an edge whose cube did not fit either)
    fine = fine_levels(state)
    within = tuple(int(n) for n in fine.shape0) if fine is not None else shape
    edge = _largest_edge(lambda s: _texture_bytes(s, n_values) <= gpu
                         and int(np.prod(s)) * EDIT_BYTES_PER_VOXEL <= memory, within)
    what = (f"{_mb(need_gpu)} MB of textures and the GPU budget is {_mb(gpu)} MB"
            if need_gpu > gpu else
            f"about {_mb(need_mem)} MB to edit ({EDIT_BYTES_PER_VOXEL} B a voxel) and "
            f"{_mb(memory)} MB are free for it (half the memory available)")
    hint = (f"choose a region edge of at most {edge} voxels" if edge else "no region fits")
    return f"an edit region of {_fmt(shape)} level-0 voxels is too big: it needs {what}; {hint}"


def _mb(n: int) -> str:
    """Bytes as MB: one decimal under 10 MB (a 0.5 MB budget is not "0 MB")."""
    mb = n / 2**20
    return f"{mb:.1f}" if mb < 10 else f"{mb:.0f}"


def _largest_edge(fits, shape) -> int:
    lo, hi = 0, int(max(shape))
    while lo < hi:                       # the largest edge e whose box (clipped to shape) fits
        mid = (lo + hi + 1) // 2
        if fits(tuple(min(mid, int(n)) for n in shape)):
            lo = mid
        else:
            hi = mid - 1
    return lo


# ---- entering -------------------------------------------------------------------------------
def enter_region(state, box=None, *, edge: int | None = None, value: int | None = None,
                 margin_mm: float = OBJECT_MARGIN_MM) -> EditRegion:
    """Read a level-0 box of the brick-cache scene into the editor: ``box`` (three level-0
    slices), else object ``value``'s box + ``margin_mm``, else ``edge`` voxels (default
    :data:`REGION_EDGE`) around the crosshair.  Refused in one line when the scene is not a
    brick-cache one, a grow preview is open, or the box does not fit (:func:`fit_refusal`).
    (The Edit tab reads on a thread instead: :func:`start_enter`.)"""
    fine, box = _box_to_enter(state, box, edge, value, margin_mm)
    return _show_region(state, fine, box, _read_box(fine, box, state.volume))


class _OnAThread:
    """Work run on its own thread for the Edit tab (the window keeps drawing): ``done`` and a
    test's ``wait``; the subclass's ``_run`` stores its result or error."""

    def _start(self, name: str, daemon: bool) -> None:
        import threading

        self._thread = threading.Thread(target=self._run, name=name, daemon=daemon)
        self._thread.start()

    @property
    def done(self) -> bool:
        return not self._thread.is_alive()

    def wait(self, timeout: float | None = None) -> bool:
        """Until the work is done (tests); False on timeout."""
        self._thread.join(timeout)
        return self.done


class PendingRead(_OnAThread):
    """A box being read on a thread for :func:`finish_enter` (the window keeps drawing)."""

    def __init__(self, fine, box, volume):
        self.fine, self.box, self._like = fine, box, volume
        self.result = self.error = None
        self.cancelled = False
        self._start("tagcast-region-read", daemon=True)

    def _run(self) -> None:
        try:
            self.result = _read_box(self.fine, self.box, self._like)
        except (TagcastError, OSError) as err:
            self.error = str(err)

    def describe(self) -> str:
        return f"reading the edit region {_fmt(tuple(s.stop - s.start for s in self.box))} at level 0…"


def start_enter(state, box=None, *, edge: int | None = None, value: int | None = None,
                margin_mm: float = OBJECT_MARGIN_MM) -> PendingRead:
    """:func:`enter_region` with the file read on a thread: the same checks and refusals now,
    the region shown by :func:`finish_enter` once the read is done."""
    fine, box = _box_to_enter(state, box, edge, value, margin_mm)
    pending = PendingRead(fine, box, state.volume)
    state.status = pending.describe()
    return pending


def finish_enter(state, pending: PendingRead) -> EditRegion | None:
    """Show the region ``pending`` read (None while it reads, when it was cancelled, or when the
    state shows another scene by now — then nothing happens); a read error is raised."""
    from tagcast.viewer.fine_levels import fine_levels

    if not pending.done or pending.cancelled:
        return None
    if pending.error is not None:
        raise TagcastError(pending.error)
    if fine_levels(state) is not pending.fine:
        return None
    return _show_region(state, pending.fine, pending.box, pending.result)


def _box_to_enter(state, box, edge, value, margin_mm):
    """(FineLevels, the level-0 box) to enter, checked: a brick-cache scene, no grow preview,
    inside the volume, fits (:func:`fit_refusal`)."""
    from tagcast.viewer.editor.state import no_preview
    from tagcast.viewer.fine_levels import fine_levels

    fine = fine_levels(state)
    if fine is None:
        raise TagcastError("an edit region is for a big OME-Zarr shown through the brick cache; "
                           "this scene is edited as it is")
    no_preview(state)
    if box is None:
        box = (object_box(state, value, margin_mm) if value is not None else
               box_around(fine.cursor(state), edge or REGION_EDGE, fine.shape0))
    box = tuple(slice(int(s.start), int(s.stop)) for s in box)
    if any(s.start < 0 or s.stop > n or s.stop <= s.start for s, n in zip(box, fine.shape0)):
        raise TagcastError(f"the edit region {box} is not inside the {_fmt(fine.shape0)} volume")
    why = fit_refusal(state, box)
    if why is not None:
        raise TagcastError(why)
    return fine, box


def _read_box(fine, box, like) -> dict:
    """The region's Volume and LabelVolume (level-0 ``box`` of ``fine``'s files, metadata as
    ``like``'s), the file label values read and the stored seeds (or None) — everything but
    showing it, so that it can run on a thread beside the viewer (readers of its own; the
    image's value range and the label compaction computed here too)."""
    from tagcast.io import zarr_edit
    from tagcast.io.zarr_io import LevelReader
    from tagcast.model.labels import labels_from_array
    from tagcast.model.volume import Volume

    labels_path = fine.labels_path
    image = LevelReader(fine.image_path).read(box)
    raw = (LevelReader(labels_path).read(box) if labels_path is not None
           else np.zeros(image.shape, np.uint16))
    saved = None if labels_path is None else zarr_edit.read_seeds(labels_path, box)
    origin = np.eye(4)
    origin[:3, 3] = [s.start for s in box]
    affine = fine.affine0 @ origin
    spacing = tuple(float(v) for v in np.linalg.norm(fine.affine0[:3, :3], axis=0))
    meta = {k: v for k, v in like.metadata.items() if k in ("format", "source_dtype", "units",
                                                            "modality", "warnings")}
    meta["edit_region"] = [[s.start, s.stop] for s in box]
    # one file, many regions: the autosave keys each box apart (a crash while editing a box is
    # offered back when that box is entered again), as it keys a DICOM folder's series
    meta["series_uid"] = "edit region " + " ".join(f"{s.start}:{s.stop}" for s in box)
    vol = Volume(image, spacing, affine, source_orientation=like.source_orientation,
                 path=str(fine.image_path), metadata=meta)
    vol.value_range()                        # cached on the volume: not counted on the UI thread
    labels = labels_from_array(raw, affine=affine, spacing=spacing,
                               path=None if labels_path is None else str(labels_path))
    if saved is not None:
        labels.metadata["seeds"] = saved     # the box's seeds as last written: the editor's layer
    return {"volume": vol, "labels": labels, "raw": raw, "seeds": saved}


def _show_region(state, fine, box, read: dict) -> EditRegion:
    """Make the read box the state's scene (the brick-cache scene's parts kept to come back)."""
    from tagcast.scene_open import OpenedScene
    from tagcast.viewer.actions.scene import show_opened

    vol, raw = read["volume"], read["raw"]
    parent = Parent(Path(fine.image_path), None if fine.labels_path is None else Path(fine.labels_path),
                    state.gpu_budget_mb, state.camera, fine.cursor(state), state.lut.copy(),
                    fine.level, _level0_counts(state, fine.level), tuple(int(n) for n in fine.shape0))
    cursor = np.clip(parent.cursor0 - [s.start for s in box], 0, np.array(vol.data.shape) - 1)
    show_opened(state, OpenedScene(vol, read["labels"], None), lut=state.lut.copy())
    state.cursor = cursor.astype(int)
    region = EditRegion(parent, box, raw, vol)
    state.edit_region = region
    state.status = region.describe()
    return region


def _level0_counts(state, level: int) -> dict:
    """{file label value: level-0 voxels} estimated from the coarse level (8^level each)."""
    lab = state.labels
    if lab is None:
        return {}
    return {int(v): int(n) << (3 * level) for v, n in zip(lab.values, lab.counts())}


def label_image_path(state) -> str:
    """Where the open region's labels are written: the OME-Zarr's label image (``IMAGE/labels/
    labels`` when it has none yet)."""
    p = _need(state).parent
    return str(p.labels_path if p.labels_path is not None else p.image_path / "labels" / "labels")


# ---- leaving --------------------------------------------------------------------------------
def region_values(state) -> np.ndarray:
    """The region's labels as file label values (what is written back), in the smallest
    unsigned dtype that holds them (the value table is int64: 8 bytes a voxel otherwise)."""
    lab = state.labels
    values = np.asarray(lab.values)
    top, low = int(values.max(initial=0)), int(values.min(initial=0))
    dtype = next((d for d in (np.uint8, np.uint16, np.uint32) if low >= 0 and top <= np.iinfo(d).max),
                 np.int64)
    return values.astype(dtype)[lab.ids]


def write_back(state) -> list:
    """Write the region's labels into the OME-Zarr's label image (level 0 and the coarser levels
    where the box touches them, names/colours of its objects, the box's seeds); the region stays
    open.  Returns the boxes written per level."""
    busy = _need(state).accepting
    if busy is not None:
        busy.wait()                     # an Accept region writing: one writer of the files at a time
    plan = _write_plan(state)
    written = _write_files(plan)
    _written(state, plan, written)
    return written


def _write_plan(state) -> dict:
    """What a write-back writes, taken from the state now (checked: no grow preview, values the
    label image holds) — the files can then be written on another thread."""
    from tagcast.io import zarr_edit
    from tagcast.viewer.editor.state import editor, no_preview

    region = _need(state)
    no_preview(state)
    ed = editor(state)
    if ed.job is not None and ed.job.running:
        raise TagcastError("a grow is running in the region; wait for it (or Discard) first")
    p = region.parent
    raw = region_values(state)
    after = zarr_edit.value_counts(raw)
    seeds = None if ed.seeds is None else ed.seeds.copy()
    if p.labels_path is not None:
        zarr_edit.check_fits(p.labels_path, list(after))      # before anything is written
    counts = zarr_edit.priority_counts(p.counts0, zarr_edit.value_counts(region.before), after)
    entries = [state.lut.entries[v] for v in after if v and v in state.lut.entries]
    return {"region": region, "raw": raw, "after": after, "seeds": seeds, "counts": counts,
            "entries": entries, "revisions": (state.labels_revision, ed.seeds_revision)}


def _write_files(plan) -> list:
    """Write a :func:`_write_plan` into the files (no state touched: safe on a thread)."""
    from tagcast.io import zarr_edit

    region, raw, after, seeds = plan["region"], plan["raw"], plan["after"], plan["seeds"]
    p = region.parent
    if p.labels_path is None:
        if not any(v for v in after) and (seeds is None or not seeds.any()):
            return []                   # nothing drawn or seeded, no label image: nothing to write
        p.labels_path = zarr_edit.create_label_image(p.image_path, dtype=np.uint16)
        zarr_edit.check_fits(p.labels_path, list(after))
    # crash-safe: every level, the names and the seeds, or none of them (io.edit_journal)
    return zarr_edit.write_box(p.labels_path, region.box, raw, plan["counts"], present=after,
                               entries=plan["entries"], seeds=seeds,
                               what=f"the edit region {zarr_edit.box_text(region.box)}")


def _written(state, plan, written) -> None:
    """The bookkeeping after the files hold ``plan``: what the file holds now, saved."""
    region, p = plan["region"], plan["region"].parent
    if not written:
        return
    p.counts0 = plan["counts"]
    region.before = plan["raw"]
    region.written += 1
    if plan["revisions"] == (state.labels_revision, state.editor.seeds_revision):
        state.history.mark_saved()      # the close prompt asks only about edits made since
    state.status = (f"wrote the region's labels ({_fmt(region.shape)} at level 0, "
                    f"{len(written) - 1} coarser levels) into {p.labels_path}")


def leave_region(state, *, write: bool = True) -> None:
    """Leave the region: with ``write`` its labels are written back first (:func:`write_back`);
    then the brick-cache scene is opened again from the file, the camera, the LUT (with the
    region's objects) and the level-0 crosshair as they were.  (The Edit tab's Accept region
    does this on a thread: :func:`start_accept`.)"""
    from tagcast.viewer.editor.state import no_preview

    region = _need(state)
    no_preview(state)
    if write:
        write_back(state)
    _show_parent(state, region, _reopen(region.parent), write)


def _reopen(p: Parent):
    """The brick-cache scene opened again from the file (safe on a thread)."""
    from tagcast.scene_open import open_scene

    return open_scene(str(p.image_path), None if p.labels_path is None else str(p.labels_path),
                      budget_mb=p.budget_mb, brick_cache=True)


def _show_parent(state, region, opened, wrote: bool) -> None:
    from tagcast.viewer.actions.scene import show_opened
    from tagcast.viewer.fine_levels import fine_levels

    p = region.parent
    lut = state.lut.copy() if wrote else p.lut
    cursor0 = np.asarray(p.cursor0)
    region.volume, region.left = None, bool(region.written)   # kept for Undo Accept region only
    state.edit_region = region if region.left else None
    show_opened(state, opened, lut=lut)
    state.camera = p.camera
    fine = fine_levels(state)
    if fine is not None:
        fine.set_cursor(state, cursor0)
    state.status = ("left the edit region; its labels are in " + str(p.labels_path) if wrote
                    else "left the edit region without writing its labels")


class PendingAccept(_OnAThread):
    """Accept region on a thread: the files written (from a snapshot taken at the click) and the
    scene reopened, for :func:`finish_accept` (the window keeps drawing)."""

    def __init__(self, state, leave: bool = True):
        self.leave = leave                  # False: Write back (the region stays open)
        self.plan = _write_plan(state)
        self.written = self.opened = self.error = None
        self.plan["region"].accepting = self
        # not a daemon: a window closed meanwhile waits for the chunks being written at exit
        self._start("tagcast-region-write", daemon=False)

    def _run(self) -> None:
        try:
            self.written = _write_files(self.plan)
            if self.leave:
                self.opened = _reopen(self.plan["region"].parent)
        except (TagcastError, OSError) as err:
            self.error = str(err)
        except Exception as err:  # noqa: BLE001 - zarr/codec errors: said, the region kept open
            # the journal leaves the label image as before (or, once committed, as after)
            self.error = (f"could not write the edit region back ({type(err).__name__}: "
                          f"{' '.join(str(err).split())[:200]}); the label image is as it was "
                          "or holds the whole write-back, and the region stays open")
        finally:
            self.plan["region"].accepting = None

    def describe(self) -> str:
        return f"writing the edit region {_fmt(self.plan['region'].shape)} back into the file…"


def start_accept(state, *, leave: bool = True) -> PendingAccept:
    """Accept region (``leave=False``: Write back) with the writing on a thread: checked and
    snapshotted now."""
    pending = PendingAccept(state, leave)
    state.status = pending.describe()
    return pending


def finish_accept(state, pending: PendingAccept) -> bool:
    """Show the brick-cache scene once ``pending`` wrote the region (False while it writes, or
    when the region was edited meanwhile: then the file holds the labels as they were at the
    click, the region stays open and the status says to accept again); a write error is raised
    (the region stays open, nothing lost)."""
    if not pending.done:
        return False
    region = pending.plan["region"]
    if pending.error is not None:
        raise TagcastError(pending.error)
    if pending.written:
        _written(state, pending.plan, pending.written)
    if not pending.leave:
        return False                    # Write back: the region stays open
    if active(state) is not region:
        return False                    # another scene meanwhile: the file is written, that is all
    if pending.plan["revisions"] != (state.labels_revision, state.editor.seeds_revision):
        state.status = ("the region was edited while it was written back: the file holds it as it "
                        "was at Accept region; Accept region again to write the rest")
        return False
    _show_parent(state, region, pending.opened, True)
    return True


def _need(state) -> EditRegion:
    region = active(state)
    if region is None:
        raise TagcastError("no edit region is open")
    return region


def undo_entries(state) -> list:
    """This session's write-backs into the brick-cache scene's label image, newest first: what
    Undo Accept region puts back, one at a time (:func:`tagcast.io.edit_journal.undo_stack`);
    none while a region is open."""
    from tagcast.io import edit_journal
    from tagcast.viewer.fine_levels import fine_levels

    fine = fine_levels(state)
    if fine is None or fine.labels_path is None or active(state) is not None:
        return []
    return edit_journal.undo_stack(fine.labels_path)


def undo_accept(state) -> None:
    """Put the newest write-back of this session back in the file as it was before it — labels
    at every level, names and seeds, the very bytes the file held — and show the brick-cache
    scene again.  Several Accepts are undone one at a time, newest first (the journal keeps
    their old chunks up to :func:`tagcast.io.edit_journal.undo_cap_bytes`)."""
    from tagcast.io import edit_journal
    from tagcast.scene_open import open_scene
    from tagcast.viewer.actions.scene import show_opened
    from tagcast.viewer.fine_levels import fine_levels

    entries = undo_entries(state)
    if not entries:
        raise TagcastError("no accepted edit region to undo in this scene")
    fine = fine_levels(state)
    labels_path = Path(fine.labels_path)
    entry = edit_journal.undo(labels_path)
    camera, cursor0 = state.camera, fine.cursor(state)
    opened = open_scene(str(fine.image_path), str(labels_path), budget_mb=state.gpu_budget_mb,
                        brick_cache=True)
    state.edit_region = None
    show_opened(state, opened, lut=state.lut.copy())
    state.camera = camera
    fine = fine_levels(state)
    if fine is not None:
        fine.set_cursor(state, cursor0)
    left = len(entries) - 1
    state.status = (f"undid {entry.what}: its labels and seeds are back as they were in "
                    f"{labels_path}" + (f"; {left} more write-back{'s' if left != 1 else ''} "
                                        "can be undone" if left else ""))
