"""The Segment editor's actions on a :class:`~tagcast.model.state.ViewerState`.

Paint / erase with a brush (a disc in a slice view, a sphere in the 3D view; radius in mm;
Slicer's editable-area rules and an intensity range), seed painting for the grow (its own
layer, :mod:`tagcast.viewer.grow_preview` runs the grow and shows the preview), merge, create
and delete objects; islands are :mod:`tagcast.viewer.edit_islands`.  The voxel work is :mod:`tagcast.model.label_edits`; this module adds what the
viewer needs around it:

* **undo / redo** — every edit is one ``Edit("region", …)`` step holding only the changed box
  (before and after, in compact IDs), the label values and the LUT entries it touched; a whole
  mouse drag is one step (:mod:`tagcast.viewer.edit_history`; :func:`restore_region` is what
  undo/redo call).
* **region uploads** — each edit bumps ``labels_revision`` and logs its box in
  ``state.label_regions``; the frame asks :func:`regions_since` and uploads only those boxes
  (the renderer's region upload), or everything when a step changed the compact IDs.

The labels are edited in place.  That is safe with the linear history: an edit always applies
to the labels that the last full replacement put there, and undo walks back over the in-place
edits before it restores an older label volume.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from tagcast.errors import TagcastError
from tagcast.model import label_edits as le
from tagcast.model import slices
from tagcast.model.labels import LabelVolume
from tagcast.model.lut import LookupTable, LutEntry
from tagcast.model.state import Edit, ViewerState, label_value
from tagcast.viewer import edit_history as _history
from tagcast.viewer.edit_history import PendingEdit as _Pending
from tagcast.viewer.edit_history import has_object, regions_since, restore_region  # noqa: F401 - the frame's, undo's
from tagcast.viewer.edit_history import mark_changed as _bump
from tagcast.viewer.edit_history import set_values as _set_values

TOOLS = ("navigate", "paint", "erase", "seeds", "islands")
ISLAND_CLICK = ("keep", "remove")
BACKGROUND_SEED = -1          # the seed layer's value for "background" seeds


@dataclass
class EditorState:
    """The Edit tab's settings and the layers it owns (seeds, the open stroke)."""

    tool: str = "navigate"
    value: int | None = None          # the object painted (file label value)
    radius_mm: float = 5.0
    rule: str = "everywhere"          # le.EDITABLE
    over: int | None = None           # the object for rule "over"
    intensity_range: tuple[float, float] | None = None
    connectivity: int = 6
    min_voxels: int = 100
    island_click: str = "keep"
    seed_value: int | None = None     # object value, or BACKGROUND_SEED
    seed_erase: bool = False          # the Seeds tool removes seeds instead
    seeds: np.ndarray | None = None   # int32, file label values, BACKGROUND_SEED, 0 = none
    seeds_revision: int = 0
    seeds_in_3d: bool = False         # seeds drawn in the 3D view (painting; Accept/Discard hide)
    seeds_wiped: int = 0              # bumped when seeds may have gone (the 3D view is redrawn)
    seed_boxes: list = field(default_factory=list)  # boxes changed since the 3D points took them
    live: bool = True                 # re-grow after each seed stroke while previewing
    grow_method: str | None = None    # None: the grower's default
    grow_overwrite: bool = False      # grow over the other objects too
    preview: object = None            # grow_preview.GrowPreview while one is shown
    job: object = None                # grow_preview.GrowJob
    grower: object = None             # the incremental SeedGrower of this volume
    grower_key: object = None
    islands_job: tuple | None = None  # (job, op, value, labels, labels_revision, click ijk | None)
    volume_key: object = None         # id of the volume the layers belong to
    _stroke: dict | None = None
    _last: tuple | None = None        # last dab voxel of the open stroke


def editor(state: ViewerState) -> EditorState:
    """The state's editor settings (created on first use; a new volume clears its layers)."""
    ed = state.editor
    if ed is None:
        ed = state.editor = EditorState()
    if ed.volume_key != id(state.volume):
        if ed.job is not None and ed.job.running:
            ed.job.cancel()
        if ed.islands_job is not None:
            ed.islands_job[0].cancel()
        ed.seeds, ed.preview, ed.job, ed.grower, ed._stroke = None, None, None, None, None
        ed.islands_job = None
        ed.volume_key = id(state.volume)
        ed.seeds_revision += 1
    return ed


# ---- settings ---------------------------------------------------------------------------------
def set_tool(state: ViewerState, tool: str) -> None:
    """Choose what a left click/drag in the views does (``navigate`` gives it back to the camera)."""
    if tool not in TOOLS:
        raise TagcastError(f"unknown editor tool {tool!r}; use one of {', '.join(TOOLS)}")
    ed = editor(state)
    ed.tool = tool
    if tool in ("paint", "erase") and ed.value is None and state.labels is not None:
        vals = state.object_values()
        ed.value = vals[0] if vals else None


def set_brush(state: ViewerState, *, radius_mm=None, rule=None, over=None, intensity_range=False) -> None:
    """Brush radius (mm, > 0), editable-area rule and object, intensity range (None: off)."""
    ed = editor(state)
    if radius_mm is not None:
        r = float(radius_mm)
        if not np.isfinite(r) or r <= 0 or r > 1000:
            raise TagcastError(f"brush radius {radius_mm!r} mm: expected a number above 0 and up to 1000")
        ed.radius_mm = r
    if rule is not None:
        if rule not in le.EDITABLE:
            raise TagcastError(f"editable area {rule!r}: use one of {', '.join(le.EDITABLE)}")
        ed.rule = rule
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
        state.labels_revision += 1
    return state.labels


def add_value(state: ViewerState, value: int) -> int:
    """Compact ID of ``value`` in the labels, adding it to the value table if it is new."""
    lab = ensure_labels(state)
    value = int(value)
    slots = _history.unused(lab)
    idx = int(np.searchsorted(lab.values, value))
    if idx < len(lab.values) and lab.values[idx] == value:
        if value in slots:                     # a deleted object's slot is taken again
            _history.set_unused(lab, slots - {value})
        return idx
    values = lab.values
    if len(values) >= 256 and slots:
        # the table outgrows uint8 IDs (a rewrite anyway): drop the unused slots first
        values = values[~np.isin(values, list(slots))]
        _history.set_unused(lab, ())
    values = np.insert(values, int(np.searchsorted(values, value)), value)
    if _set_values(lab, values):
        _bump(state, None)      # compact IDs moved: the whole ID texture changes
    return lab.compact_of(value)


def lut_row(state: ViewerState, value: int, name: str | None = None) -> LutEntry:
    """The LUT row of ``value``: the table's own, or a default-coloured new one named ``name``
    (not stored: the caller stores it as part of its undo step)."""
    e = state.lut.entries.get(int(value))
    if e is None:
        e = LookupTable.for_values([int(value)]).entries[int(value)]
        if name:
            e = replace(e, name=name)
    return e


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


# ---- brush strokes ----------------------------------------------------------------------------
def begin_stroke(state: ViewerState) -> None:
    """A mouse press with a brush tool: the dabs until :func:`end_stroke` are one undo step."""
    ed = editor(state)
    if ed.tool not in ("paint", "erase", "seeds"):
        return
    if ed.tool in ("paint", "erase"):
        from tagcast.viewer import grow_preview

        if grow_preview.active(state):
            raise TagcastError("accept or discard the grow preview before painting labels")
        ensure_labels(state)
        if ed.tool == "paint" and ed.value is None:
            raise TagcastError("choose the object to paint (or create one) first")
    if ed.tool == "seeds":
        if ed.seed_value is None and not ed.seed_erase:
            raise TagcastError("choose the object the seeds are for (or Background) first")
        seed_layer(state, 0 if ed.seed_erase else ed.seed_value)
        ed.seeds_in_3d = True
    pending = _Pending(state, "seeds" if ed.tool == "seeds" else "labels")
    if ed.tool == "paint":
        add_value(state, ed.value)    # before the first dab: a rewrite of IDs happens once
        if ed.value not in state.lut.entries:
            pending.lut(ed.value, lut_row(state, ed.value))
    ed._stroke = {"pending": pending}
    ed._last = None


def dab(state: ViewerState, ijk, *, plane_axis: int | None = None) -> None:
    """One brush dab at voxel ``ijk`` (a disc in the plane of ``plane_axis``, else a sphere); the
    segment from the previous dab of the stroke is filled so fast drags leave no gaps."""
    ed = editor(state)
    if ed._stroke is None:
        begin_stroke(state)
        if ed._stroke is None:
            return
    points = [tuple(ijk)] if ed._last is None else le.stroke_points(ed._last, ijk)[1:]
    ed._last = tuple(int(v) for v in ijk)
    pending: _Pending = ed._stroke["pending"]
    spacing = state.volume.spacing
    for p in points:
        brush = le.brush_mask(state.volume.data.shape[:3], p, radius_mm=ed.radius_mm,
                              spacing=spacing, plane_axis=plane_axis)
        if ed.tool == "seeds":
            val = 0 if ed.seed_erase else ed.seed_value
            ok = brush.mask
            if ed.intensity_range is not None:
                ok = ok & le.editable(ed.seeds[brush.box], image_block=state.volume.data[brush.box],
                                      intensity_range=ed.intensity_range)
            change = le.paint(ed.seeds, le.BrushMask(brush.box, ok), val)
            if change is not None:
                pending.add(change, upload=False)
                seeds_touched(ed, change.box)
                ed.seeds_wiped += val == 0       # painting only adds points over the picture
            continue
        pending.add(_label_dab(state, ed, brush))


def _label_dab(state: ViewerState, ed: EditorState, brush: le.BrushMask):
    """Paint (the brush's object) or erase (0) under ``brush`` by the editable-area rule."""
    lab = state.labels
    over = None
    if ed.rule == "over":
        if ed.over is None or not has_object(lab, ed.over):
            return None  # painting over an absent object changes nothing
        over = lab.compact_of(ed.over)
    value = lab.compact_of(ed.value) if ed.tool == "paint" else 0
    return le.paint(lab.ids, brush, value, rule=ed.rule, over=over, image=state.volume.data,
                    intensity_range=ed.intensity_range)


def end_stroke(state: ViewerState) -> Edit | None:
    """Mouse released: the stroke becomes one undo step."""
    ed = editor(state)
    if ed._stroke is None:
        return None
    pending: _Pending = ed._stroke["pending"]
    ed._stroke, ed._last = None, None
    name = {"paint": "paint", "erase": "erase", "seeds": "seeds"}[ed.tool]
    return pending.commit(name)


def paint_stroke(state: ViewerState, points, *, plane_axis: int | None = None) -> Edit | None:
    """A whole stroke through voxel ``points`` (what a drag does), one undo step."""
    begin_stroke(state)
    for p in points:
        dab(state, p, plane_axis=plane_axis)
    return end_stroke(state)


# ---- objects: create, delete, merge -----------------------------------------------------------
def create_object(state: ViewerState, name: str | None = None) -> int:
    """A new, empty object (the next value above the largest), chosen as the brush's object."""
    lab = ensure_labels(state)
    known = [int(v) for v in lab.values] + list(state.lut.entries)
    value = max(known + [0]) + 1
    pending = _Pending(state)
    add_value(state, value)
    pending.lut(value, lut_row(state, value, name or f"object {value}"))
    pending.commit(f"create object {value}")
    set_value(state, value)
    state.status = f"created object {value}"
    return value


def _no_preview(state: ViewerState) -> None:
    from tagcast.viewer import grow_preview

    if grow_preview.active(state):
        raise TagcastError("accept or discard the grow preview first")


def delete_object(state: ViewerState, value: int) -> None:
    """Delete an object: its voxels become 0 and its row goes."""
    value = label_value(value)
    _no_preview(state)
    lab = state.labels
    if not has_object(lab, value):
        raise TagcastError(f"no object with label {value} to delete")
    pending = _Pending(state)
    # its voxels become 0; its compact ID stays as an unused slot, so no other ID moves and
    # only the object's box is uploaded
    pending.add(le.relabel(lab.ids, {lab.compact_of(value): 0}))
    _history.set_unused(lab, _history.unused(lab) | {value})
    name = lut_row(state, value).name
    pending.lut(value, None)
    pending.commit(f"delete object {value}")
    state.status = f"deleted {value}: {name} (Ctrl+Z undoes)"
    ed = editor(state)
    if ed.value == value:
        ed.value = None


def merge_objects(state: ViewerState, values, into: int | None = None) -> int:
    """Merge objects: every voxel of ``values`` becomes ``into`` (default: the smallest value);
    the merged rows go.  Returns the value kept."""
    vals = sorted({label_value(v) for v in values})
    _no_preview(state)
    lab = state.labels
    if lab is None or len(vals) < 2:
        raise TagcastError("select two or more objects to merge")
    missing = [v for v in vals if not has_object(lab, v)]
    if missing:
        raise TagcastError(f"cannot merge: no object with label {missing[0]}")
    into = vals[0] if into is None else label_value(into)
    pending = _Pending(state)
    target = add_value(state, into)
    # the merged objects' voxels take the kept ID; their IDs stay as unused slots (see delete)
    pending.add(le.relabel(lab.ids, {lab.compact_of(v): target for v in vals if v != into}))
    _history.set_unused(lab, _history.unused(lab) | {v for v in vals if v != into})
    for v in vals:
        if v != into:
            pending.lut(v, None)
    pending.commit(f"merge {', '.join(map(str, vals))} into {into}")
    state.status = f"merged {', '.join(map(str, vals))} into {into}: {lut_row(state, into).name}"
    state.selection = {into}
    return into


# ---- mouse: slice views and the 3D view ---------------------------------------------------------
def takes_mouse(state: ViewerState) -> bool:
    """Whether a left click/drag in the views goes to the editor (a tool other than navigate)."""
    return state.editor is not None and state.editor.tool != "navigate" and state.volume is not None


def slice_voxel(state: ViewerState, view: str, u: float, v: float):
    """The voxel under normalised (u, v) of a slice view's picture, or None outside it."""
    shape = state.volume.data.shape[:3]
    rc = slices.uv_to_pixel(view, float(u), float(v), shape)
    if rc is None:
        return None
    index = int(state.cursor[slices.fixed_axis(view)])
    return slices.slice_to_voxel(view, rc[0], rc[1], index, shape)


def press(state: ViewerState, ijk, *, plane_axis: int | None) -> None:
    """Mouse press at voxel ``ijk`` with the active tool (islands: one click; brushes: a stroke)."""
    ed = editor(state)
    if ijk is None:
        return
    if ed.tool == "islands":
        from tagcast.viewer.edit_islands import island_click

        island_click(state, ijk)
        return
    begin_stroke(state)
    dab(state, ijk, plane_axis=plane_axis)


def move(state: ViewerState, ijk, *, plane_axis: int | None) -> None:
    """Mouse moved with the button held."""
    ed = editor(state)
    if ed._stroke is not None and ijk is not None:
        dab(state, ijk, plane_axis=plane_axis)


def pick_voxel_3d(state: ViewerState, x: float, y: float, width: float, height: float):
    """The first voxel of a visible object along the ray under (x, y) of the 3D view (window
    units, top-left origin), found on the CPU by stepping half a voxel; None when it hits none."""
    if state.volume is None or state.labels is None or width <= 0 or height <= 0:
        return None
    cam = state.camera
    m = cam.projection_matrix(width / height) @ cam.view_matrix()
    inv = np.linalg.inv(m)
    ndc = np.array([2 * x / width - 1, 1 - 2 * y / height])
    ends = []
    for z in (-1.0, 1.0):
        p = inv @ np.array([ndc[0], ndc[1], z, 1.0])
        ends.append(p[:3] / p[3])
    to_vox = np.linalg.inv(np.asarray(state.labels.affine, float))
    a, b = ((to_vox @ np.append(e, 1.0))[:3] for e in ends)
    shape = np.array(state.labels.ids.shape)
    # clip the segment to the render's clip box (the renderer's voxel bounds), step half a voxel
    box_lo = np.asarray(state.settings.clip_min, float) * shape - 0.5
    box_hi = np.asarray(state.settings.clip_max, float) * shape - 0.5
    t0, t1 = 0.0, 1.0
    d = b - a
    for ax in range(3):
        lo, hi = box_lo[ax], box_hi[ax]
        if abs(d[ax]) < 1e-12:
            if not lo <= a[ax] <= hi:
                return None
            continue
        ta, tb = sorted(((lo - a[ax]) / d[ax], (hi - a[ax]) / d[ax]))
        t0, t1 = max(t0, ta), min(t1, tb)
    if t0 >= t1:
        return None
    n = int(np.ceil((t1 - t0) * np.linalg.norm(d) * 2)) + 1
    pts = np.rint(a[None] + np.linspace(t0, t1, n)[:, None] * d[None]).astype(int)
    pts = np.clip(pts, 0, shape - 1)
    focus = state.lut.focus_array(state.labels.values)
    hit = focus[state.labels.ids[pts[:, 0], pts[:, 1], pts[:, 2]]]
    if not hit.any():
        return None
    return tuple(int(v) for v in pts[int(np.argmax(hit))])


# ---- seeds ------------------------------------------------------------------------------------
def set_seed_value(state: ViewerState, value) -> None:
    """The object the seed brush paints for; ``BACKGROUND_SEED`` (-1) for background seeds."""
    editor(state).seed_value = BACKGROUND_SEED if value == BACKGROUND_SEED else label_value(value)


def clear_seeds(state: ViewerState) -> None:
    """Remove every seed (one undo step)."""
    ed = editor(state)
    if ed.seeds is None or not ed.seeds.any():
        return
    pending = _Pending(state, "seeds")
    box = le.bbox(ed.seeds != 0)
    before = ed.seeds[box].copy()
    ed.seeds[box] = 0
    pending.add(le.LabelChange(box, before, ed.seeds[box].copy()), upload=False)
    pending.commit("clear seeds")
    seeds_touched(ed, box)
    ed.seeds_wiped += 1


MAX_SEED_BOXES = 64


def seeds_touched(ed: EditorState, box) -> None:
    """The seed layer changed inside ``box`` (None: anywhere): a new revision, and the box for
    the 3D points (:mod:`tagcast.viewer.edit_seeds3d` re-reads only these boxes)."""
    ed.seeds_revision += 1
    if box is None or len(ed.seed_boxes) >= MAX_SEED_BOXES:
        ed.seed_boxes[:] = [None]
    elif ed.seed_boxes[:1] != [None]:
        ed.seed_boxes.append(box)


def overlay_key(state: ViewerState) -> tuple:
    """What the seed overlay of the slice views depends on (part of their texture key)."""
    ed = state.editor
    return (None,) if ed is None else (ed.seeds_revision, id(ed.seeds))


def decorate_slice(state: ViewerState, view: str, img: np.ndarray) -> np.ndarray:
    """Draw the seeds of this slice into the slice picture, opaque in their object's colour
    (background seeds white)."""
    ed = state.editor
    if ed is None or ed.seeds is None:
        return img
    index = int(state.cursor[slices.fixed_axis(view)])
    sl = slices.extract(ed.seeds, view, index)
    if not sl.any():
        return img
    for v in np.unique(sl[sl != 0]):
        if v == BACKGROUND_SEED:
            rgb = (255, 255, 255)
        else:
            rgba = lut_row(state, int(v)).rgba
            rgb = tuple(int(c * 255 + 0.5) for c in rgba[:3])
        img[sl == v, :3] = rgb
    return img


# ---- keys ------------------------------------------------------------------------------------
KEYS = {"b": "paint", "e": "erase", "g": "seeds", "n": "navigate"}


def key(state: ViewerState, name: str) -> bool:
    """The editor's shortcuts: B paint, E erase, G seeds, N navigate, [ and ] brush size."""
    if name in KEYS:
        set_tool(state, KEYS[name])
        state.status = f"edit tool: {KEYS[name]}"
        return True
    if name in ("[", "]"):
        scale_radius(state, 1 / 1.25 if name == "[" else 1.25)
        return True
    return False
