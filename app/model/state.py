"""Everything the viewer shows, in one plain object, plus the undo/redo history.

Pure Python + numpy, no GL, no ImGui.  The panel and the tests change a :class:`ViewerState`
only through :mod:`tagcast.viewer.actions`; the window and the headless UI read it every frame and upload
what changed (the LUT's ``revision``, :attr:`ViewerState.labels_revision`, ...).

Undo covers what a user would call "my edits", one :class:`Edit` each: lookup-table edits
(``"lut"``: colour, opacity, name, visibility, mode, solo, bulk focus changes, loading a LUT
file or preset), label replacements (``"labels"``: a segmentation result, opening another label
file) and the Segment editor's steps (``"region"``: a paint, erase or seed stroke, clearing the
seeds, an accepted grow, an islands operation, creating, deleting or merging objects — each
holding only the box it changed; :mod:`tagcast.viewer.editor.history`).  Camera moves, slice
positions and render settings are not undoable, as in every volume viewer we compared with.
"""

from __future__ import annotations

import json
import os
import weakref
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tagcast.atomic import atomic_write_text
from tagcast.model.camera import OrbitCamera
from tagcast.errors import TagcastError
from tagcast.model.labels import LabelVolume
from tagcast.model.layout import slabs, slow_axis
from tagcast.model.lut import LookupTable, LutEntry
from tagcast.model.render_settings import RenderSettings
from tagcast.model.volume import Volume

MAX_REGION_LOG = 256          # region log entries kept for the uploader


# ---- undo / redo -------------------------------------------------------------------------------
def return_freed_memory() -> None:
    """Hand memory freed by dropped label arrays back to the system (glibc ``malloc_trim``).

    Measured: after 200 label replacements at 96³ and a new scene, every array was freed but RSS
    stayed +171 MB (glibc keeps freed heap pages); after ``malloc_trim(0)`` it was back to the
    start.  A no-op where there is no glibc."""
    global _malloc_trim
    if _malloc_trim is None:
        try:
            import ctypes

            _malloc_trim = ctypes.CDLL("libc.so.6").malloc_trim
        except (OSError, AttributeError):
            _malloc_trim = False
    if _malloc_trim:
        _malloc_trim(0)


_malloc_trim = None


@dataclass
class Edit:
    """One undoable step.

    ``kind`` is ``"lut"`` (``before``/``after`` map label value → LutEntry, or None for "absent")
    or ``"labels"`` (``before``/``after`` are ``(LabelVolume, LookupTable)`` pairs, with the
    editor's seed layer as a third item when the replacement changed it: a Restore, a file's seeds).
    ``merge_key`` lets a slider drag collapse into one step: consecutive edits with the same key
    merge until :meth:`History.seal` is called (the panel seals when a widget is released).
    """

    kind: str
    description: str
    before: object
    after: object
    merge_key: object = None


class History:
    """A linear undo/redo stack of :class:`Edit` records, bounded by count and by bytes.

    Label replacements keep whole label volumes alive (a 512³ segmentation is 128 MB), so the
    stacks are also bounded by ``max_bytes``: the label arrays and LUT copies they hold, counted
    once each.  When a push goes over either bound the oldest steps are dropped (the newest
    step always stays undoable); :attr:`dropped` counts them and :attr:`drop_note` says so for
    the status line.
    """

    #: estimated bytes of one LUT entry in a kept copy (measured: ~0.5 kB per LutEntry deep copy)
    LUT_ENTRY_BYTES = 512

    def __init__(self, limit: int = 200, max_bytes: int = 256 * 2**20):
        self.limit = limit
        self.max_bytes = int(max_bytes)
        self.undo_stack: list[Edit] = []
        self.redo_stack: list[Edit] = []
        self._sealed = True
        self.dropped = 0
        self.drop_note = ""
        self._saved_top: Edit | None = None   # the top undo step when the work was last saved

    def push(self, edit: Edit) -> None:
        """Record an edit already applied.  Merges into the top edit when keys match and unsealed."""
        top = self.undo_stack[-1] if self.undo_stack else None
        if (not self._sealed and top is not None and edit.merge_key is not None
                and top.merge_key == edit.merge_key and top.kind == edit.kind == "lut"):
            merged = dict(edit.after)
            top.after = {**top.after, **merged}
            for k, v in edit.before.items():
                top.before.setdefault(k, v)
        else:
            self.undo_stack.append(edit)
        self.redo_stack.clear()
        self._sealed = edit.merge_key is None
        self._enforce_bounds()

    def _enforce_bounds(self) -> None:
        dropped = 0
        while len(self.undo_stack) > 1 and (len(self.undo_stack) > self.limit
                                            or self.nbytes() > self.max_bytes):
            del self.undo_stack[0]
            dropped += 1
        if dropped:
            return_freed_memory()
            self.dropped += dropped
            self.drop_note = (f"undo history full: the {self.dropped} oldest step"
                              f"{'s' if self.dropped != 1 else ''} can no longer be undone "
                              f"(limit {self.limit} steps, {self.max_bytes / 2**20:.0f} MB)")

    def nbytes(self) -> int:
        """Bytes of label arrays and LUT copies the stacks keep alive (each object once)."""
        seen: set[int] = set()
        total = 0
        for edit in (*self.undo_stack, *self.redo_stack):
            if edit.kind == "region":  # a Segment-editor step keeps only its box, both sides
                total += edit.before.nbytes + edit.after.nbytes
                continue
            if edit.kind != "labels":
                continue
            for labels, lut, *seeds in (edit.before, edit.after):
                if labels is not None and id(labels) not in seen:
                    seen.add(id(labels))
                    total += int(labels.ids.nbytes)
                for layer in seeds:
                    if layer is not None and id(layer) not in seen:
                        seen.add(id(layer))
                        total += int(layer.nbytes)
                if id(lut) not in seen:
                    seen.add(id(lut))
                    total += len(lut.entries) * self.LUT_ENTRY_BYTES
        return total

    def seal(self) -> None:
        """End the current merge group (a slider was released)."""
        self._sealed = True

    @property
    def can_undo(self) -> bool:
        return bool(self.undo_stack)

    @property
    def can_redo(self) -> bool:
        return bool(self.redo_stack)

    def mark_saved(self) -> None:
        """The work as it stands is saved (or freshly opened): :attr:`unsaved` is False until
        the next step is recorded, undone or redone.  Seals the top step, so a later LUT drag
        does not merge into the saved one."""
        self._saved_top = self.undo_stack[-1] if self.undo_stack else None
        self._sealed = True

    @property
    def unsaved(self) -> bool:
        """Whether any step was recorded, undone or redone since :meth:`mark_saved` (or the
        last :meth:`clear`): undoing back to the saved step counts as saved again."""
        top = self.undo_stack[-1] if self.undo_stack else None
        return top is not self._saved_top

    def clear(self) -> None:
        had_labels = any(e.kind == "labels" for e in (*self.undo_stack, *self.redo_stack))
        self.undo_stack.clear()
        self.redo_stack.clear()
        self._sealed = True
        self.dropped = 0
        self.drop_note = ""
        self._saved_top = None
        if had_labels:
            return_freed_memory()


# ---- recent files ------------------------------------------------------------------------------
def config_dir() -> Path:
    """The user config folder: ``$XDG_CONFIG_HOME/tagcast`` or ``~/.config/tagcast``."""
    base = os.environ.get("XDG_CONFIG_HOME") or os.path.join(os.path.expanduser("~"), ".config")
    return Path(base) / "tagcast"


class RecentFiles:
    """The last few opened files, kept in ``recent.json`` in the user config folder.

    Reading never fails (a missing or corrupt file is an empty list); writing is atomic and a
    failure to write (read-only home) is ignored — recent files are a convenience.
    """

    def __init__(self, path: Path | None = None, limit: int = 10):
        self.path = Path(path) if path is not None else config_dir() / "recent.json"
        self.limit = limit

    def load(self) -> list[str]:
        try:
            data = json.loads(self.path.read_text())
            return [str(p) for p in data.get("recent", []) if isinstance(p, str)][: self.limit]
        except (OSError, ValueError, AttributeError):
            return []

    def add(self, path: str) -> list[str]:
        """Put ``path`` (absolute) first; returns the new list."""
        path = os.path.abspath(str(path))
        items = [path] + [p for p in self.load() if p != path]
        items = items[: self.limit]
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            atomic_write_text(self.path, json.dumps({"recent": items}, indent=1), force=True)
        except (OSError, TagcastError):
            pass  # recent files are a convenience: an unwritable config folder loses nothing
        return items


# ---- the state ---------------------------------------------------------------------------------
def label_value(value) -> int:
    """``value`` as an object's label value: a nonzero integer (TagcastError otherwise)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        if not (isinstance(value, (float, np.floating)) and float(value).is_integer()):
            raise TagcastError(f"label value {value!r}: expected an integer")
    value = int(value)
    if value == 0:
        raise TagcastError("label 0 is the anonymous context; it has no row in the lookup table")
    if abs(value) >= 2**63:
        raise TagcastError(f"label value {value}: out of the 64-bit range label files hold")
    return value


@dataclass
class ObjectStats:
    """Per compact ID: voxel count and volume in mL (index 0 = anonymous)."""

    counts: np.ndarray
    ml: np.ndarray


#: ViewerState._scan_alone's mark for "the scan was shown alone with no labels at all"
_NO_LABELS = object()


def _holds_no_voxel(ids: np.ndarray, slab_voxels: int = 1 << 22) -> bool:
    """Whether ``ids`` are all 0, read slab by slab across the slowest memory axis and stopping
    at the first labelled slab: a labelled scan answers after a few slabs, and a big
    memory-mapped file is not paged in whole at every label edit (this runs once per labels
    revision, i.e. after each stroke)."""
    return not any(ids[box].any() for box in slabs(ids.shape, slow_axis(ids), slab_voxels))


@dataclass
class ViewerState:
    """What the viewer shows and how.  Change it through :mod:`tagcast.viewer.actions`.

    Attributes (the main ones)
    --------------------------
    volume, labels, lut, camera, settings
        The scene.  ``labels`` may be None (intensity only); ``lut`` is keyed by file label value.
    selection : set of int
        Selected object rows (file label values).
    cursor : ndarray (3,) int
        The crosshair voxel (i, j, k); the three slice views show the planes through it.
    window, level : float
        Grey window/level of the slice views (data units).
    overlay_alpha, overlay_outline, show_overlay
        Label overlay on the slice views.
    interacting : bool
        True while the user drags in the 3D view: it renders at ``drag_scale`` resolution, with
        steps of at least ``drag_step`` voxels and shading only if ``drag_shading`` (measured on
        llvmpipe: that keeps a drag frame of the 192³ demo at 960×640 near 35 ms of CPU; the
        picture refines to the full settings on the first frame after the drag).
    error : str or None
        A message for the error popup (the app keeps running).
    """

    volume: Volume | None = None
    labels: LabelVolume | None = None
    lut: LookupTable = field(default_factory=LookupTable)
    camera: OrbitCamera = field(default_factory=OrbitCamera)
    settings: RenderSettings = field(default_factory=RenderSettings)
    selection: set = field(default_factory=set)
    filter_text: str = ""
    cursor: np.ndarray = field(default_factory=lambda: np.zeros(3, int))
    window: float = 400.0
    level: float = 40.0
    overlay_alpha: float = 0.45
    overlay_outline: bool = False
    show_overlay: bool = True
    show_crosshair: bool = True
    panel_visible: bool = True
    show_slices: bool = True
    interacting: bool = False
    drag_scale: float = 0.4
    drag_step: float = 2.0
    drag_shading: bool = False
    history: History = field(default_factory=History)
    recent: list = field(default_factory=list)
    error: str | None = None
    status: str = ""
    labels_revision: int = 0
    volume_revision: int = 0
    screenshot_requests: list = field(default_factory=list)
    quit_requested: bool = False
    editor: object = None            # the Segment editor's EditorState (viewer.editor.state)
    label_regions: list = field(default_factory=list)  # (labels_revision, box) of region edits
    gpu_budget_mb: float | None = None   # `tagcast view --gpu-budget` (None: the default rule)
    brick_cache: bool = False        # `tagcast view`: big OME-Zarr files through the brick cache
    opened_scene: object = None      # scene_open.OpenedScene handed to the frame (view CLI, File tab)
    multiscale: object = None        # viewer.fine_levels.FineLevels of a brick-cache scene, or None
    edit_region: object = None       # viewer.editor.region.EditRegion (a box edited at level 0)
    _stats: ObjectStats | None = None
    _stats_key: object = None
    _empty: bool = False
    _empty_key: object = None
    #: what the 3D view last showed the scan alone for, no object having voxels (see
    #: keep_scan_as_context): a weak reference to those labels (not their id(), which labels
    #: opened after them can get once they are freed; weak, not to hold freed labels' memory),
    #: _NO_LABELS when there were none, None when it did not
    _scan_alone: object = None
    #: the user set "context" (Render tab): the viewer no longer turns it on by itself
    context_chosen: bool = False

    # ---- derived, cached ---------------------------------------------------------------------
    def object_stats(self) -> ObjectStats:
        """Voxel counts and mL per compact ID of the current labels (cached per labels revision)."""
        key = (id(self.labels), self.labels_revision)
        if self._stats is None or self._stats_key != key:
            if self.labels is None:
                counts = np.zeros(1, np.int64)
                voxel_ml = 0.0
            else:
                counts = self.labels.counts()
                voxel_ml = float(np.prod(self.labels.spacing)) / 1000.0
            self._stats = ObjectStats(counts=counts, ml=counts * voxel_ml)
            self._stats_key = key
        return self._stats

    def object_values(self) -> list[int]:
        """File label values that get a row in the table: the labels' values except 0 (all LUT
        keys when there are no labels).  LUT entries for absent labels stay in the LUT, unlisted,
        and so do the editor's unused slots (``labels.metadata["unused_values"]``: objects it
        deleted or merged away, whose compact IDs it keeps so that no other ID moves)."""
        if self.labels is None:
            return sorted(self.lut.entries)
        unused = self.labels.metadata.get("unused_values", ())
        return [int(v) for v in self.labels.values[1:] if int(v) not in unused]

    def entry(self, value) -> LutEntry:
        """The LUT entry of a label value; a new one, *not stored*, when the LUT lacks it (in the
        colour :func:`tagcast.model.distinct_colour.new_row_colours` gives it, as New object and
        the views do) (an edit stores it through the undo history, so undo removes it again).

        Raises TagcastError for 0 (the anonymous context has no row) and for non-integers."""
        value = label_value(value)
        e = self.lut.entries.get(value)
        if e is None:      # the colour its row will get: the new-row rule beside the objects shown
            from tagcast.model.distinct_colour import new_row_colours

            rgba = new_row_colours(self.lut, [*self.object_values(), value],
                                   self.settings.background)[value]
            e = LutEntry(value, f"label {value}", rgba)
        return e

    def effective_settings(self) -> RenderSettings:
        """The settings the next 3D frame uses: reduced resolution while dragging, and the
        baseline (intensity) mode when there are no labels to tag with."""
        changes = {}
        if self.interacting:
            changes["resolution_scale"] = min(self.settings.resolution_scale, self.drag_scale)
            changes["step"] = max(self.settings.step, self.drag_step)
            changes["shading"] = self.settings.shading and self.drag_shading
        if self.settings.mode != "baseline" and (self.labels is None or self.labels_empty()):
            # no labelled voxel yet (e.g. the editor's first, empty object): the tagged modes
            # would draw nothing at all, so the scan stays visible until an object has voxels
            changes["mode"] = "baseline"
            self._scan_alone = _NO_LABELS if self.labels is None else weakref.ref(self.labels)
        return self.settings.replace(**changes) if changes else self.settings

    def keep_scan_as_context(self) -> bool:
        """Before a 3D frame: when the first object gets voxels after the view showed the scan
        alone (objects made from strokes), turn "context" on — the scan stays, faint, around the
        objects, instead of the view dropping from the whole scan to one small object on black
        (docs/walk-session9.md: "after the first Accept the MR was gone from 3D").  Only while
        the user has not set "context" themselves, and only for objects drawn into those labels
        (labels opened or restored over them are the user's own scene: left as they come); said
        in the status line.  True when turned on."""
        if self._scan_alone is None or self.labels is None or self.labels_empty():
            return False
        # edited in place, or the editor's own empty labels made over none (New object, the
        # first stroke) — not labels opened or restored over them
        shown_for, self._scan_alone = self._scan_alone, None
        if shown_for is _NO_LABELS:
            drawn = (self.labels.metadata or {}).get("source") == "editor"
        else:
            drawn = shown_for() is self.labels
        if not drawn:
            return False
        if self.context_chosen or self.settings.context or self.settings.mode == "baseline":
            return False
        self.settings = self.settings.replace(context=True)
        note = ("the scan stays in the 3D view as faint context around the objects (Render tab: "
                "untick 'context' to see the objects alone)")
        # after what the edit said (a grow's warning must not be lost under this line)
        self.status = f"{self.status}; {note}" if self.status else note
        return True

    def labels_empty(self) -> bool:
        """Whether the labels hold no object voxel (cached per labels revision)."""
        key = (id(self.labels), self.labels_revision)
        if self._empty_key != key:
            self._empty = self.labels is not None and _holds_no_voxel(self.labels.ids)
            self._empty_key = key
        return self._empty

    def labels_changed(self, box=None) -> None:
        """Announce a label edit — the one way to: the labels changed inside ``box`` (a tuple of
        slices), or everywhere / in their compact IDs (None: the frame uploads the whole ID
        texture).  Bumps :attr:`labels_revision` and logs the box in :attr:`label_regions`,
        which the frame reads back (``tagcast.viewer.editor.history.regions_since``)."""
        self.labels_revision += 1
        log = self.label_regions
        log.append((self.labels_revision, box))
        del log[:-MAX_REGION_LOG]
