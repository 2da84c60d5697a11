"""The Segment editor's state: the tool, the brush and island settings, the seed layer, the
grow preview and the background jobs — and the label table of the viewer state it edits.

The bottom of :mod:`tagcast.viewer.editor`: it imports no other module of the package.  Every
other editor module reads and writes an :class:`EditorState` (``state.editor``, made by
:func:`editor`), and the label table through :func:`ensure_labels` / :func:`add_value` /
:func:`lut_row`.
"""

from __future__ import annotations

import enum
import weakref
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from tagcast.errors import TagcastError
from tagcast.model import label_edits as le
from tagcast.model import labels as label_table
from tagcast.model.labels import LabelVolume
from tagcast.model.lut import LookupTable, LutEntry
from tagcast.model.state import ViewerState, label_value
from tagcast.scene_file import EDIT_BACKGROUND, edit_entry_ok
from tagcast.viewer.jobs import ProgressJob

if TYPE_CHECKING:
    from tagcast.segmentation.grow import SeedGrower

BACKGROUND_SEED = -1          # the seed layer's value for "background" seeds
ISLAND_CLICK = ("keep", "remove")
MAX_SEED_BOXES = 64


class Tool(str, enum.Enum):
    """What a left click/drag in the views does; each tool is one effect
    (:data:`tagcast.viewer.editor.tools.EFFECTS`)."""

    NAVIGATE = "navigate"
    PAINT = "paint"
    ERASE = "erase"
    SEEDS = "seeds"
    ISLANDS = "islands"
    SCISSORS = "scissors"
    THRESHOLD = "threshold"
    FILL_BETWEEN = "fill_between"
    SMOOTHING = "smoothing"
    MARGIN = "margin"
    HOLLOW = "hollow"
    LOGICAL = "logical"
    STATISTICS = "statistics"

    def __str__(self) -> str:
        return self.value


@dataclass
class GrowPreview:
    """A grow result on show in ``labels`` (= ``state.labels``, edited in place); ``original``
    is a copy of the labels from before (IDs, value table, unused slots)."""

    original: LabelVolume
    original_lut: LookupTable
    labels: LabelVolume
    #: the one object seeded when nothing grew against it (no background seeds, no other
    #: object's seeds): its front took every free voxel, which the panel says
    alone: int | None = None


@dataclass(kw_only=True)
class GrowJob(ProgressJob):
    """The grow from seeds on a thread; ``seeds_revision`` is the seed layer it grew from."""

    what: ClassVar[str] = "grow"
    taken: bool = False
    seeds_revision: int = -1
    exact: bool = False          # a full flood (Grow, or the live re-grow's follow-up)
    incremental: bool = False    # the grower continued its last front (a quick live preview)
    alone: int | None = None     # the one seeded object, when no other seed competed with it
    regrown: tuple = ()          # accepted objects this grow re-grows from their seeds
    settled: tuple = ()          # accepted objects it keeps as they are (their seeds model-only)
    kept_cuts: dict = field(default_factory=dict)  # re-grown object → its cut voxels kept cut
    cuts_barred: bool = False    # the cuts barred only their own object (others may take them)
    kept_added: dict = field(default_factory=dict)  # re-grown object → its added voxels kept


@dataclass(kw_only=True)
class IslandsJob(ProgressJob):
    """Finding the pieces of object ``value`` on a thread, for islands operation ``op`` (a click
    at ``ijk`` for ``click_keep`` / ``click_remove``); applied only if ``labels`` is still the
    state's labels at ``labels_revision``."""

    what: ClassVar[str] = "islands"
    op: str
    value: int
    labels: LabelVolume
    labels_revision: int
    ijk: tuple | None = None


@dataclass
class Stroke:
    """An open brush stroke: its undo step so far and the last dab's voxel."""

    pending: object                   # history.PendingEdit
    last: tuple | None = None


@dataclass
class EditorState:
    """The Edit tab's settings and the layers it owns (seeds, the open stroke)."""

    tool: Tool = Tool.NAVIGATE
    value: int | None = None          # the object painted (file label value)
    radius_mm: float = 5.0
    rule: str = "everywhere"          # le.EDITABLE
    over: int | None = None           # the object for rule "over"
    intensity_range: tuple[float, float] | None = None
    connectivity: int = 26           # islands: as grow from seeds floods
    min_voxels: int = 100
    island_click: str = "keep"
    seed_value: int | None = None     # object value, or BACKGROUND_SEED
    seed_erase: bool = False          # the Seeds tool removes seeds instead
    seeds: np.ndarray | None = None   # int32, file label values, BACKGROUND_SEED, 0 = none
    seeds_revision: int = 0
    # object values whose seeds changed since their last Accept: a Grow re-grows these (and
    # never-accepted objects); accepted objects without new seeds stay as they are and wall the
    # front in, with every background seed painted so far (the layer survives Accept)
    regrow_values: set = field(default_factory=set)
    accepted: dict = field(default_factory=dict)   # object value → the Edit that accepted it,
    #                                                 or OPENED (opened from a file with its seeds)
    seeds_in_3d: bool = False         # seeds drawn in the 3D view (painting; Accept/Discard hide)
    seeds_wiped: int = 0              # bumped when seeds may have gone (the 3D view is redrawn)
    seed_boxes: list = field(default_factory=list)  # boxes changed since the 3D points took them
    live: bool = True                 # re-grow after each seed stroke while previewing
    accept_pending: bool = False      # Accept waits for the grow of the last strokes
    grow_method: str | None = None    # None: the grower's default
    grow_overwrite: bool = False      # grow over the other objects too
    preview: GrowPreview | None = None
    job: GrowJob | None = None
    grower: SeedGrower | None = None  # the incremental grower of this volume
    grower_key: tuple | None = None
    grower_data: object = None  # weakref.ref to the image array the grower was made for
    islands_job: IslandsJob | None = None
    volume_ref: object = None         # weakref.ref to the volume the layers belong to
    stroke: Stroke | None = None
    options: dict = field(default_factory=dict)   # the label tools' settings, by Tool (label_tools)


#: ``EditorState.accepted`` of an object opened with its seeds (a .seg.nrrd): as saved, it is
#: not re-grown by the next object's Grow unless its seeds change
OPENED = "opened"


def mark_opened(ed: EditorState, label_values) -> None:
    """The objects of opened labels (``label_values``) that have seeds in ``ed.seeds`` are as
    saved: accepted (corrections painted after their Accept included), not re-grown by the next
    object's Grow, as in the session that made them."""
    seeded = set() if ed.seeds is None else set(np.unique(ed.seeds[ed.seeds > 0]).tolist())
    ed.accepted = {int(v): OPENED for v in label_values if v != 0 and int(v) in seeded}
    ed.regrow_values = set()


def reference(obj):
    """A callable returning ``obj``: a weak reference where its type allows one (None and
    types without weak references are held as they are)."""
    try:
        return weakref.ref(obj)
    except TypeError:
        return lambda: obj


def editor(state: ViewerState) -> EditorState:
    """The state's editor settings (created on first use; a new volume clears its layers)."""
    ed = state.editor
    if ed is None:
        ed = state.editor = EditorState()
    # By reference, not id(): a new volume can get a freed volume's id, and would then
    # inherit its seeds, preview and grower.
    if ed.volume_ref is None or ed.volume_ref() is not state.volume:
        if ed.job is not None and ed.job.running:
            ed.job.cancel()
        if ed.islands_job is not None:
            ed.islands_job.cancel()
        ed.seeds, ed.preview, ed.job, ed.grower, ed.stroke = None, None, None, None, None
        ed.regrow_values, ed.accepted = set(), {}
        ed.islands_job = None
        ed.volume_ref = reference(state.volume)
        ed.seeds_revision += 1
    return ed


def previewing(state: ViewerState) -> bool:
    """Whether a grow preview is on show (label edits wait for Accept or Discard)."""
    return state.editor is not None and state.editor.preview is not None


def no_preview(state: ViewerState) -> None:
    """Refuse a label edit while a grow preview is on show."""
    if previewing(state):
        raise TagcastError("accept or discard the grow preview first")


# ---- brush settings ------------------------------------------------------------------------------
def checked_mm(mm, what: str, most: float = 1000.0) -> float:
    """A length the user typed, in mm: a number above 0 and up to ``most`` (TagcastError naming
    ``what`` otherwise) — the brush radius and the label tools' sizes."""
    d = float(mm)
    if not np.isfinite(d) or d <= 0 or d > most:
        raise TagcastError(f"{what} {mm!r} mm: expected a number above 0 and up to {most:g}")
    return d


def checked_choice(value, choices, what: str):
    """``value`` when it is one of ``choices``, else a TagcastError naming ``what`` and listing
    the choices — the editor's option menus set from the API."""
    if value not in choices:
        raise TagcastError(f"{what} {value!r}: use one of {', '.join(map(str, choices))}")
    return value


def set_brush(state: ViewerState, *, radius_mm=None, rule=None, over=None, intensity_range=False) -> None:
    """Brush radius (mm, > 0), editable-area rule and object, intensity range (None: off)."""
    ed = editor(state)
    if radius_mm is not None:
        ed.radius_mm = checked_mm(radius_mm, "brush radius")
    if rule is not None:
        ed.rule = checked_choice(rule, le.EDITABLE, "editable area")
    if over is not None:
        ed.over = label_value(over)
    if intensity_range is not False:
        if intensity_range is not None:
            lo, hi = (float(v) for v in intensity_range)
            if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
                raise TagcastError(f"intensity range {intensity_range!r}: expected low ≤ high")
            intensity_range = (lo, hi)
        ed.intensity_range = intensity_range


def set_value(state: ViewerState, value: int) -> None:
    """The object the brush paints (a file label value).  The seeds follow it unless another
    object (or Background) was chosen for them."""
    ed = editor(state)
    value = label_value(value)
    if ed.seed_value is None or ed.seed_value == ed.value:
        ed.seed_value = value
    ed.value = value


def choose_listed_object(state: ViewerState) -> None:
    """The Edit tab's *object* and *seeds for* choices name objects the labels hold: a choice
    the labels still hold is kept, else the first object is chosen through :func:`set_value`
    (the seeds follow it), as Paint's first pick and Slicer's selected segment.  Called where
    labels come in whole — a scene opened, an autosave restored — which leave no choice of
    their own (the live path's New object makes one), and after every undo and redo (an
    undone New object or first Grow takes the chosen object away)."""
    ed = editor(state)
    values = state.object_values() if state.labels is not None else []
    if ed.seed_value not in values and ed.seed_value != BACKGROUND_SEED:
        ed.seed_value = None               # another scene's object: no longer in the menu
    if ed.value not in values:
        ed.value = None
        if values:
            set_value(state, values[0])


#: how a saved scene and an autosave write "seeds for: Background" (objects: their label value)
BACKGROUND_CHOICE = EDIT_BACKGROUND


def edit_choice(state: ViewerState) -> dict:
    """The Edit tab's *object* and *seeds for* choices as a saved scene and an autosave record
    them: ``{"object": value or None, "seeds_for": value, "background" or None}``."""
    ed = state.editor
    if ed is None:
        return {"object": None, "seeds_for": None}
    target = BACKGROUND_CHOICE if ed.seed_value == BACKGROUND_SEED else ed.seed_value
    return {"object": ed.value, "seeds_for": target}


def choose_recorded_objects(state: ViewerState, choice: dict | None) -> None:
    """Bring back the *object* and *seeds for* choices a scene or an autosave recorded
    (:func:`edit_choice`) — the object the user last worked on — where the labels still hold
    them; the rest (none recorded: a file older than the record; an object gone) as
    :func:`choose_listed_object` chooses.  A recorded object without a usable seeds target
    takes the seeds too (as :func:`set_value` makes them follow)."""
    if choice is None:
        choose_listed_object(state)
        return
    ed = editor(state)
    values = state.object_values() if state.labels is not None else []
    obj, target = choice.get("object"), choice.get("seeds_for")
    ed.value = obj if obj is not None and edit_entry_ok("object", obj) and obj in values else None
    if target == BACKGROUND_CHOICE:
        ed.seed_value = BACKGROUND_SEED
    elif target is not None and edit_entry_ok("seeds_for", target) and target in values:
        ed.seed_value = target
    else:
        ed.seed_value = ed.value
    choose_listed_object(state)


def scale_radius(state: ViewerState, factor: float) -> None:
    """``[`` / ``]``: brush radius × factor, kept within 0.5–500 mm."""
    ed = editor(state)
    ed.radius_mm = float(np.clip(ed.radius_mm * float(factor), 0.5, 500.0))
    state.status = f"brush radius {ed.radius_mm:.1f} mm"


# ---- label values and LUT rows ----------------------------------------------------------------
def ensure_labels(state: ViewerState) -> LabelVolume:
    """The labels to edit; an empty label volume on the volume's grid if there are none yet."""
    if state.volume is None:
        raise TagcastError("open a volume before editing labels")
    if state.labels is None:
        vol = state.volume
        state.labels = LabelVolume(ids=np.zeros(vol.data.shape[:3], np.uint8),
                                   values=np.zeros(1, np.int64), affine=np.asarray(vol.affine, float),
                                   spacing=tuple(vol.spacing), metadata={"source": "editor"})
        state.labels_changed(None)
    return state.labels


def add_value(state: ViewerState, value: int) -> int:
    """Compact ID of ``value`` in the labels, adding it to the value table if it is new."""
    lab = ensure_labels(state)
    value = int(value)
    slots = label_table.unused(lab)
    idx = int(np.searchsorted(lab.values, value))
    if idx < len(lab.values) and lab.values[idx] == value:
        if value in slots:                     # a deleted object's slot is taken again
            label_table.set_unused(lab, slots - {value})
        return idx
    values = lab.values
    if len(values) >= 256 and slots:
        # the table outgrows uint8 IDs (a rewrite anyway): drop the unused slots first
        values = values[~np.isin(values, list(slots))]
        label_table.set_unused(lab, ())
    values = np.insert(values, int(np.searchsorted(values, value)), value)
    if label_table.set_values(lab, values):
        state.labels_changed(None)      # compact IDs moved: the whole ID texture changes
    return lab.compact_of(value)


def lut_row(state: ViewerState, value: int, name: str | None = None) -> LutEntry:
    """The LUT row of ``value``: the table's own, or a new one named ``name`` (not stored: the
    caller stores it as part of its undo step) in the palette colour farthest from the colours
    of the objects in focus and the background (the new-row rule,
    :func:`tagcast.model.distinct_colour.new_row_colours`: the value's golden-angle colour could
    all but repeat another object's)."""
    e = state.lut.entries.get(int(value))
    if e is None:      # ViewerState.entry's row: the colour the views already give the value
        e = state.entry(int(value))
        e = replace(e, name=name or e.name)
    return e


# ---- the seed layer ------------------------------------------------------------------------------
def seed_layer(state: ViewerState, value: int) -> np.ndarray:
    """The seed layer, made (int16: half the memory of int32, 256 MB at 512³) or widened so it
    holds label ``value``."""
    ed = editor(state)
    if ed.seeds is None:
        ed.seeds = np.zeros(state.volume.data.shape[:3], np.int16)
        seeds_touched(ed, None)
    if not np.iinfo(ed.seeds.dtype).min <= int(value) <= np.iinfo(ed.seeds.dtype).max:
        ed.seeds = ed.seeds.astype(np.int64 if abs(int(value)) >= 2**31 else np.int32)
        seeds_touched(ed, None)
    return ed.seeds


def seeds_touched(ed: EditorState, box) -> None:
    """The seed layer changed inside ``box`` (None: anywhere): a new revision, and the box for
    the 3D points (:mod:`tagcast.viewer.editor.seeds3d` re-reads only these boxes)."""
    ed.seeds_revision += 1
    if box is None or len(ed.seed_boxes) >= MAX_SEED_BOXES:
        ed.seed_boxes[:] = [None]
    elif ed.seed_boxes[:1] != [None]:
        ed.seed_boxes.append(box)
