"""Every user action of the viewer, as a function on a :class:`~tagcast.model.state.ViewerState`.

The panel turns widget changes into calls of these functions, the window turns mouse and keys
into them, and the tests call them directly — so what a test does is what a click does.
No GL, no ImGui.  Functions that can fail on user input (files) raise
:class:`~tagcast.errors.TagcastError`; the UI wrappers :func:`report` them into ``state.error``
(the error popup) instead of crashing.
"""

from __future__ import annotations

import math
import os
from dataclasses import replace

import numpy as np

from tagcast.model import slices
from tagcast.model.camera import OrbitCamera
from tagcast.errors import TagcastError
from tagcast.model.labels import LabelVolume
from tagcast.model.lut_files import LUT_PRESETS, load_lut_arg, preset_lut  # noqa: F401 - used by panel/view
from tagcast.model.lut import OBJECT_MODES, LookupTable
from tagcast.model.state import Edit, RecentFiles, ViewerState, label_value
from tagcast.model.transfer_functions import CT_PRESETS  # noqa: F401 - the panel's preset buttons
from tagcast.model.volume import Volume, sample_voxels

LUT_SUFFIXES = (".json", ".ctbl", ".txt", ".lut", ".label")

ORBIT_DEG_PER_PX = 0.4
MAX_ZOOM_STEPS = 1000.0  # wheel steps per call; 1.1**1000 is far past the zoom clamp anyway


def _finite(name: str, value) -> float:
    """``value`` as a finite float, or TagcastError naming the argument."""
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise TagcastError(f"{name}: expected a number, got {value!r}") from None
    if not math.isfinite(v):
        raise TagcastError(f"{name}: expected a finite number, got {value!r}")
    return v


def _floats(name: str, values) -> tuple[float, ...]:
    try:
        return tuple(_finite(name, c) for c in values)
    except TypeError:
        raise TagcastError(f"{name}: expected a sequence of numbers, got {values!r}") from None


# ---- scene ---------------------------------------------------------------------------------------
def load_scene(state: ViewerState, volume: Volume, labels: LabelVolume | None = None,
               lut: LookupTable | None = None) -> None:
    """Show a new volume (and labels/LUT): frames the camera, centres the crosshair, picks a
    window/level, clears selection and history (a new file is not an undoable edit)."""
    if volume.is_2d:
        raise TagcastError("the viewer shows 3D volumes; this is a 2D image "
                           "(use 'tagcast segment' for 2D images)", path=volume.path)
    if labels is not None and tuple(labels.ids.shape) != tuple(volume.data.shape):
        raise TagcastError(f"labels have shape {labels.ids.shape} but the volume has "
                           f"{volume.data.shape}; open labels made for this volume", path=labels.path)
    state.volume = volume
    state.labels = labels
    state.lut = lut if lut is not None else (
        LookupTable.for_labels(labels) if labels is not None else LookupTable())
    _complete_lut(state)
    state.camera = OrbitCamera.framing(volume.affine, volume.data.shape)
    state.cursor = np.array(volume.data.shape[:3]) // 2
    state.window, state.level = default_window_level(volume)
    from tagcast.model.render_settings import ct_transfer_function, transfer_function_for_range

    lo, hi = volume.value_range()
    tf = ct_transfer_function() if looks_like_ct(volume) else transfer_function_for_range(lo, hi)
    state.settings = state.settings.replace(transfer_function=tf)
    state.selection = set()
    state.history.clear()
    state.volume_revision += 1
    state.labels_changed(None)
    state.camera_revision += 1


def _complete_lut(state: ViewerState) -> None:
    """Give every label value a LUT row (default colour) so the table lists all objects."""
    if state.labels is None:
        return
    missing = [int(v) for v in state.labels.values[1:] if int(v) not in state.lut.entries]
    if missing:
        state.lut.entries.update(LookupTable.for_values(missing).entries)
        state.lut.revision += 1


def looks_like_ct(volume: Volume) -> bool:
    """CT in Hounsfield units: said so by the file (units HU / modality CT), or integer data that
    reaches air (≤ −900) — NIfTI files rarely say what they hold."""
    meta = volume.metadata
    if str(meta.get("units", "")).upper() == "HU" or str(meta.get("modality", "")).upper() == "CT":
        return True
    lo, hi = volume.value_range()
    return volume.data.dtype.kind in "iu" and lo <= -900 and hi >= 200


def default_window_level(volume: Volume) -> tuple[float, float]:
    """Soft-tissue window for CT (HU), else the 1st–99th percentile range of the data."""
    if looks_like_ct(volume):
        return 400.0, 40.0
    data = volume.data
    sample = sample_voxels(data, 200_000)
    lo, hi = (float(v) for v in np.percentile(sample, [1, 99]))
    if hi <= lo:
        lo, hi = volume.value_range()
        hi = hi if hi > lo else lo + 1
    return hi - lo, (hi + lo) / 2


# ---- LUT edits (undoable) ------------------------------------------------------------------------
def _apply_entries(state: ViewerState, entries: dict) -> None:
    state.lut.apply_entries(entries)


def _edit(state: ViewerState, description: str, new_entries: dict, merge_key=None) -> None:
    """Apply ``{value: LutEntry}`` and record the step for undo."""
    before = {v: (replace(state.lut.entries[v]) if v in state.lut.entries else None) for v in new_entries}
    if all(before[v] == new_entries[v] for v in new_entries):
        return  # no-op edits (a widget reporting the same value) leave no undo step
    _apply_entries(state, new_entries)
    state.history.push(Edit("lut", description, before,
                            {v: replace(e) for v, e in new_entries.items()}, merge_key))


def set_colour(state: ViewerState, value: int, rgba, *, merge: bool = True) -> None:
    """Set an object's RGBA (3 or 4 floats in [0, 1])."""
    e = state.entry(value)
    rgba = _floats("colour", rgba)
    if len(rgba) == 3:
        rgba = rgba + (e.rgba[3],)
    _edit(state, f"colour of {value}", {e.value: replace(e, rgba=rgba)},
          ("rgba", e.value) if merge else None)


def set_opacity(state: ViewerState, value: int, alpha: float, *, merge: bool = True) -> None:
    """Set an object's opacity (alpha in [0, 1])."""
    e = state.entry(value)
    _edit(state, f"opacity of {value}", {e.value: replace(e, rgba=e.rgba[:3] + (_finite("opacity", alpha),))},
          ("rgba", e.value) if merge else None)


def rename(state: ViewerState, value: int, name: str, *, merge: bool = True) -> None:
    """Rename an object."""
    e = state.entry(value)
    _edit(state, f"name of {value}", {e.value: replace(e, name=str(name))},
          ("name", e.value) if merge else None)


def set_visible(state: ViewerState, value: int, visible: bool) -> None:
    """Show or hide one object (hidden objects are anonymous to the renderer)."""
    e = state.entry(value)
    _edit(state, f"{'show' if visible else 'hide'} {value}", {e.value: replace(e, visible=bool(visible))})


def set_mode(state: ViewerState, value: int, mode: str) -> None:
    """Per-object render mode: dvr, mip, iso or contour."""
    if mode not in OBJECT_MODES:
        raise TagcastError(f"unknown object mode {mode!r}; use one of {', '.join(OBJECT_MODES)}")
    e = state.entry(value)
    _edit(state, f"mode of {value}", {e.value: replace(e, mode=mode)})


def set_ramp(state: ViewerState, value: int, ramp) -> None:
    """Per-object intensity ramp ``(low, high)`` or None (flat colour)."""
    e = state.entry(value)
    if ramp is not None:
        ramp = _floats("ramp", ramp)
        if len(ramp) != 2:
            raise TagcastError(f"ramp of {value}: expected (low, high), got {ramp!r}")
    _edit(state, f"ramp of {value}", {e.value: replace(e, ramp=ramp)})


def _set_visibility(state: ViewerState, description: str, visible_of) -> None:
    values = state.object_values()
    new = {}
    for v in values:
        e = state.entry(v)
        want = bool(visible_of(v, e))
        if want != e.visible:
            new[v] = replace(e, visible=want)
    if new:
        _edit(state, description, new)


def solo(state: ViewerState, value: int) -> None:
    """Show only this object (all the others hidden); solo again on the sole object shows all."""
    value = label_value(value)
    values = state.object_values()
    only = all(state.entry(v).visible == (v == int(value)) for v in values)
    if only:
        _set_visibility(state, "show all", lambda v, e: True)
    else:
        _set_visibility(state, f"solo {value}", lambda v, e: v == int(value))


def filtered_values(state: ViewerState) -> list[int]:
    """The table rows that pass the name filter (case-insensitive substring, or the label number)."""
    text = state.filter_text.strip().lower()
    values = state.object_values()
    if not text:
        return values
    return [v for v in values if text in state.entry(v).name.lower() or text == str(v)]


def focus_all(state: ViewerState) -> None:
    """Show every object that passes the filter."""
    rows = set(filtered_values(state))
    _set_visibility(state, "show all", lambda v, e: True if v in rows else e.visible)


def focus_none(state: ViewerState) -> None:
    """Hide every object that passes the filter."""
    rows = set(filtered_values(state))
    _set_visibility(state, "hide all", lambda v, e: False if v in rows else e.visible)


def focus_invert(state: ViewerState) -> None:
    """Invert visibility of the objects that pass the filter."""
    rows = set(filtered_values(state))
    _set_visibility(state, "invert", lambda v, e: (not e.visible) if v in rows else e.visible)


def focus_only_filtered(state: ViewerState) -> None:
    """Show exactly the objects that pass the filter, hide all others (one undo step: "find
    kidney, show just those" in one click)."""
    rows = set(filtered_values(state))
    _set_visibility(state, "show only the filtered rows", lambda v, e: v in rows)


def set_filter(state: ViewerState, text: str) -> None:
    state.filter_text = str(text)


def seal(state: ViewerState) -> None:
    """A continuous edit (slider, colour drag, typing) ended: the next edit is a new undo step."""
    state.history.seal()


# ---- selection -----------------------------------------------------------------------------------
def select(state: ViewerState, value: int | None, *, add: bool = False) -> None:
    """Select an object's row (``add`` keeps the others, toggling this one); None clears."""
    if value is None:
        if not add:
            state.selection = set()
        return
    value = label_value(value)
    if value not in state.object_values():
        raise TagcastError(f"no object with label {value} to select")
    if add:
        state.selection ^= {value}
    else:
        state.selection = {value}


def select_all(state: ViewerState) -> None:
    state.selection = set(filtered_values(state))


def select_none(state: ViewerState) -> None:
    state.selection = set()


def select_invert(state: ViewerState) -> None:
    state.selection = set(filtered_values(state)) - state.selection


# ---- undo / redo ---------------------------------------------------------------------------------
def undo(state: ViewerState) -> bool:
    """Undo the last table edit or label replacement; False when there is nothing to undo."""
    return _step(state, "undo")


def redo(state: ViewerState) -> bool:
    """Redo the last undone step; False when there is nothing to redo."""
    return _step(state, "redo")


def _step(state: ViewerState, verb: str) -> bool:
    """Move one edit from the undo stack to the redo stack (or back) and apply that side."""
    h = state.history
    source, target = (h.undo_stack, h.redo_stack) if verb == "undo" else (h.redo_stack, h.undo_stack)
    if not source:
        return False
    edit = source.pop()
    _restore(state, edit, edit.before if verb == "undo" else edit.after)
    target.append(edit)
    h.seal()
    state.status = f"{verb}: {edit.description}"
    return True


def _restore(state: ViewerState, edit: Edit, side) -> None:
    if edit.kind == "lut":
        _apply_entries(state, side)
    elif edit.kind == "region":
        from tagcast.viewer.editor.tools import restore

        restore(state, side)  # a Segment-editor edit: only its box changes
    else:
        labels, lut = side
        old_revision = state.lut.revision
        state.labels = labels
        state.lut = lut.copy()
        # a restored LUT must look "changed" to the uploader, whatever revision it was saved with
        state.lut.revision = max(state.lut.revision, old_revision) + 1
        state.selection &= set(state.object_values())
        state.labels_changed(None)


def replace_labels(state: ViewerState, labels: LabelVolume, lut: LookupTable | None = None,
                   description: str = "replace labels") -> None:
    """Replace the label volume (segmentation result, another label file); undoable."""
    if state.volume is not None and tuple(labels.ids.shape) != tuple(state.volume.data.shape[:3]):
        raise TagcastError(f"labels have shape {labels.ids.shape} but the volume has "
                           f"{state.volume.data.shape}; open labels made for this volume", path=labels.path)
    before = (state.labels, state.lut.copy())
    new_lut = lut.copy() if lut is not None else LookupTable.for_labels(labels)
    state.labels = labels
    state.lut = new_lut
    _complete_lut(state)
    state.lut.revision = max(state.lut.revision, before[1].revision) + 1
    state.selection &= set(state.object_values())
    state.labels_changed(None)
    dropped = state.history.dropped
    state.history.push(Edit("labels", description, before, (labels, state.lut.copy())))
    if state.history.dropped != dropped:
        state.status = state.history.drop_note


# ---- files ---------------------------------------------------------------------------------------
def report(state: ViewerState, fn, *args, **kw):
    """Run an action; a TagcastError (or an OS error) becomes the error popup, never a crash."""
    try:
        return fn(state, *args, **kw)
    except TagcastError as err:
        state.error = str(err)
    except OSError as err:
        state.error = f"{getattr(err, 'filename', '') or ''}: {err.strerror or err}".lstrip(": ")
    return None


def _remember(state: ViewerState, path) -> None:
    state.recent = RecentFiles().add(str(path))


def open_volume(state: ViewerState, path, labels_path=None, lut_path=None) -> None:
    """Open a volume file (and optionally labels and a LUT) and show it."""
    from tagcast.io import load_labels, load_volume

    vol = load_volume(str(path))
    labels = load_labels(str(labels_path), like=vol) if labels_path else None
    lut = None
    if lut_path:
        from tagcast.model.lut_files import load_lut

        lut = load_lut(str(lut_path))
    load_scene(state, vol, labels, lut)
    _remember(state, path)
    state.status = f"opened {os.path.basename(str(path))}"


def open_labels(state: ViewerState, path) -> None:
    """Open a label file on the current volume's grid (replaces the labels; undoable)."""
    if state.volume is None:
        raise TagcastError("open a volume before its labels", path=path)
    from tagcast.io import load_labels

    labels = load_labels(str(path), like=state.volume)
    replace_labels(state, labels, description=f"open {os.path.basename(str(path))}")
    _remember(state, path)


def load_lut_file(state: ViewerState, path) -> None:
    """Load a LUT (our JSON, Slicer colour table, ITK-SNAP label file); undoable.

    Entries for labels the file does not mention keep their current look."""
    from tagcast.model.lut_files import load_lut

    lut = load_lut(str(path))
    new = {int(v): replace(e) for v, e in lut.entries.items()}
    before = {v: (replace(state.lut.entries[v]) if v in state.lut.entries else None) for v in new}
    _apply_entries(state, new)
    state.history.push(Edit("lut", f"load {os.path.basename(str(path))}", before, new))
    _remember(state, path)




def apply_lut_preset(state: ViewerState, name: str) -> None:
    """Replace the table's look with a built-in preset (undoable; labels it lacks keep theirs)."""
    values = state.labels.values if state.labels is not None else None
    lut = preset_lut(name, values)
    new = {int(v): replace(e) for v, e in lut.entries.items()}
    before = {v: (replace(state.lut.entries[v]) if v in state.lut.entries else None) for v in new}
    _apply_entries(state, new)
    state.history.push(Edit("lut", f"preset {name}", before, new))


#: the panel's switch that allows replacing files (the GUI's --force)
OVERWRITE_SWITCH = "overwrite existing files"


def _refuse_overwrite(path, force: bool) -> None:
    """The GUI's own words for an existing output file (the writers' say --force, a CLI option)."""
    if not force and os.path.lexists(str(path)):
        raise TagcastError(f"already exists; tick '{OVERWRITE_SWITCH}' (next to the Save button) "
                           "to replace it, or choose another name", path=path)


def save_lut_file(state: ViewerState, path, force: bool = False) -> None:
    """Save the LUT (format from the suffix); refuses to overwrite unless ``force``."""
    from tagcast.model.lut_files import save_lut

    _refuse_overwrite(path, force)
    save_lut(state.lut, str(path), force=force)
    state.status = f"saved {os.path.basename(str(path))}"


def save_labels_file(state: ViewerState, path, force: bool = False) -> None:
    """Write the labels atomically (file values, the volume's grid); refuses to overwrite."""
    if state.labels is None:
        raise TagcastError("there are no labels to save", path=path)
    _refuse_overwrite(path, force)
    from tagcast.io import write_labels

    written = write_labels(state.labels, str(path), force=force, lut=state.lut)  # .seg.nrrd: names
    name = os.path.basename(os.path.normpath(str(written)))
    if os.path.isdir(written):   # a mask folder (a name ending in /): say what it now holds
        masks = sum(1 for f in os.listdir(written) if f.endswith((".nii.gz", ".nii")))
        name = f"{name}/ ({masks} masks)"
    state.status = f"saved {name}"


def read_path(current: Volume | None, path) -> tuple[str, object]:
    """Read what :func:`open_path` opens, without touching any state (a background thread may
    call it): ``("lut", path)`` for a LUT file (by suffix; read when applied), ``("labels",
    LabelVolume)`` for labels on ``current``'s grid (a .seg.nrrd or mask folder, or an integer
    file on the same grid), else ``("volume", Volume)``."""
    p = str(path)
    if p.lower().endswith(LUT_SUFFIXES):
        return "lut", p
    from tagcast.io import load_labels, load_volume

    vol = load_volume(p)
    same_file = current is not None and current.path is not None and \
        os.path.abspath(current.path) == os.path.abspath(p)
    label_format = vol.metadata.get("lut") is not None  # a .seg.nrrd or a mask folder
    if (current is not None and not same_file and not vol.is_2d
            and (label_format or (vol.data.shape == current.data.shape
                                  and vol.data.dtype.kind in "iub" and _looks_like_labels(vol.data)))):
        return "labels", load_labels(p, like=current)
    return "volume", vol


def apply_read_path(state: ViewerState, path, kind: str, obj) -> None:
    """Put what :func:`read_path` read into the scene (labels: undoable)."""
    if kind == "lut":
        load_lut_file(state, obj)
        return
    if kind == "labels":
        replace_labels(state, obj, description=f"open {os.path.basename(str(path))}")
    else:
        load_scene(state, obj)
    _remember(state, path)


def open_path(state: ViewerState, path) -> None:
    """Open whatever was dropped on the window: a LUT (by suffix), labels for the current volume
    (a .seg.nrrd or mask folder, or an integer file on the same grid), or a new volume."""
    apply_read_path(state, path, *read_path(state.volume, path))


def _looks_like_labels(data: np.ndarray) -> bool:
    """Integer, non-negative, at most 512 distinct values (a subsample): labels, not a CT/MR."""
    sample = sample_voxels(data, 100_000)
    return bool(sample.min() >= 0) and len(np.unique(sample)) <= 512


# ---- camera --------------------------------------------------------------------------------------
def set_view(state: ViewerState, name: str) -> None:
    """A standard anatomical view (anterior, left, posterior, right, superior, inferior)."""
    state.camera.set_view(name)
    state.camera_revision += 1


def reset_view(state: ViewerState) -> None:
    """Frame the whole volume from the front."""
    if state.volume is not None:
        state.camera = OrbitCamera.framing(state.volume.affine, state.volume.data.shape)
    else:
        state.camera = OrbitCamera()
    state.camera_revision += 1


def orbit(state: ViewerState, dx_px: float, dy_px: float) -> None:
    """Mouse drag by (dx, dy) screen pixels turns the view (right drag = turn right)."""
    dx_px, dy_px = _finite("orbit dx", dx_px), _finite("orbit dy", dy_px)
    state.camera.orbit(-dx_px * ORBIT_DEG_PER_PX, dy_px * ORBIT_DEG_PER_PX)
    state.camera_revision += 1


def pan(state: ViewerState, dx_px: float, dy_px: float, view_height_px: float) -> None:
    """Drag the scene with the mouse (moves with the cursor)."""
    dx_px, dy_px = _finite("pan dx", dx_px), _finite("pan dy", dy_px)
    h = max(_finite("view height", view_height_px), 1.0)
    state.camera.pan_by(-dx_px / h, dy_px / h)
    state.camera_revision += 1


def zoom(state: ViewerState, wheel_steps: float) -> None:
    """Mouse wheel: one step = 10 % closer (positive) or further (negative)."""
    steps = min(max(_finite("zoom steps", wheel_steps), -MAX_ZOOM_STEPS), MAX_ZOOM_STEPS)
    state.camera.zoom_by(1.1 ** steps)
    state.camera_revision += 1


def begin_drag(state: ViewerState, now: float | None = None) -> None:
    """The user started dragging in the 3D view: render at reduced resolution."""
    state.interacting = True
    state.touch_interaction(now)


def end_drag(state: ViewerState, now: float | None = None) -> None:
    """Drag over: the next frame refines to full resolution."""
    state.interacting = False
    state.touch_interaction(now)


def object_anchor(state: ViewerState, value: int):
    """(centroid ijk as floats, the object's voxel nearest to it) — the centroid of a curved
    object can lie outside it, the anchor voxel never does.  None when the object is absent."""
    value = label_value(value)
    if state.labels is None or value not in state.labels.values[1:]:
        return None
    c = state.labels.compact_of(value)
    idx = np.nonzero(state.labels.ids == c)
    if not len(idx[0]):
        return None
    pts = np.stack(idx, axis=1)
    centroid = pts.mean(axis=0)
    nearest = pts[np.argmin(((pts - centroid) ** 2).sum(axis=1))]
    return centroid, nearest


def centre_on(state: ViewerState, value: int) -> None:
    """Centre the 3D view on an object's centroid and put the crosshair on the object."""
    anchor = object_anchor(state, value)
    if anchor is None:
        return
    centroid, nearest = anchor
    world = state.labels.affine @ np.append(centroid, 1.0)
    state.camera.target = world[:3]
    state.camera.pan = np.zeros(2)
    state.cursor = nearest.astype(int)
    state.camera_revision += 1


# ---- render settings -----------------------------------------------------------------------------
def set_setting(state: ViewerState, **changes) -> None:
    """Change render settings (validated by RenderSettings; a bad value raises TagcastError).

    ``transfer_function=None`` (the default ramp) becomes the ramp's points over the volume's
    range, so the editor always has points to show and edit."""
    from dataclasses import fields as _fields

    unknown = sorted(set(changes) - {f.name for f in _fields(state.settings)})
    if unknown:
        raise TagcastError(f"unknown render setting(s) {', '.join(unknown)}")
    if "transfer_function" in changes and changes["transfer_function"] is None and state.volume is not None:
        from tagcast.model.render_settings import default_transfer_function_for

        changes["transfer_function"] = default_transfer_function_for(state.volume)
    state.settings = state.settings.replace(**changes)


def load_tf_file(state: ViewerState, path) -> None:
    """Load a transfer-function JSON file (``{"points": [[value, r, g, b, a], …]}``) and show
    the context it colours."""
    from tagcast.model import transfer_functions

    set_setting(state, transfer_function=transfer_functions.load_tf_file(path), context=True)
    state.status = f"transfer function: {os.path.basename(str(path))}"


def save_tf_file(state: ViewerState, path, force: bool = False) -> None:
    """Save the transfer function as drawn (the default ramp's points when none was set)."""
    from tagcast.model import transfer_functions

    _refuse_overwrite(path, force)
    transfer_functions.save_tf_file(transfer_function_points(state), path, force=force)
    state.status = f"saved {os.path.basename(str(path))}"


def transfer_function_points(state: ViewerState) -> list[tuple]:
    """The transfer function's points as drawn: the settings' own, or the default ramp (over the
    volume's range, [0, 1] without a volume) when they are None."""
    from tagcast.model.render_settings import default_transfer_function, default_transfer_function_for

    pts = state.settings.transfer_function
    if pts is not None:
        return list(pts)
    return default_transfer_function_for(state.volume) if state.volume is not None else default_transfer_function()


def _tf_index(pts: list, index) -> int:
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not -len(pts) <= index < len(pts):
        raise TagcastError(f"transfer function point {index!r} does not exist "
                           f"(there are {len(pts)}: 0 to {len(pts) - 1})")
    return int(index)


def apply_ct_preset(state: ViewerState, name: str) -> None:
    """Bone / soft tissue / lung: slice window/level and the context transfer function."""
    try:
        p = CT_PRESETS[name]
    except KeyError:
        raise TagcastError(f"unknown preset {name!r}; use one of {', '.join(CT_PRESETS)}") from None
    state.window, state.level = p["window"], p["level"]
    state.settings = state.settings.replace(transfer_function=[tuple(map(float, q)) for q in p["tf"]],
                                            context=True)


def set_tf_point(state: ViewerState, index: int, point) -> None:
    """Move/recolour transfer-function point ``index`` to ``(value, r, g, b, a)``; keeps order."""
    pts = transfer_function_points(state)
    point = _floats("transfer function point", point)
    if len(point) != 5:
        raise TagcastError(f"transfer function point: expected (value, r, g, b, a), got {point!r}")
    pts[_tf_index(pts, index)] = point
    pts.sort(key=lambda p: p[0])
    set_setting(state, transfer_function=pts)


def add_tf_point(state: ViewerState, value: float) -> None:
    """Insert a point at ``value`` with the colour the transfer function has there."""
    value = _finite("transfer function value", value)
    pts = transfer_function_points(state)
    xs = np.array([p[0] for p in pts])
    rgba = [float(np.interp(value, xs, [p[c] for p in pts])) for c in range(1, 5)]
    pts.append((float(value), *rgba))
    pts.sort(key=lambda p: p[0])
    set_setting(state, transfer_function=pts)


def remove_tf_point(state: ViewerState, index: int) -> None:
    pts = transfer_function_points(state)
    index = _tf_index(pts, index)
    if len(pts) > 1:
        del pts[index]
        set_setting(state, transfer_function=pts)


def intensity_histogram(volume: Volume, bins: int = 128) -> tuple[np.ndarray, np.ndarray]:
    """(counts, edges) of a subsample of the data — the backdrop of the TF editor (log-scaled by
    the panel)."""
    if isinstance(bins, bool) or not isinstance(bins, (int, np.integer)) or not 1 <= bins <= 100_000:
        raise TagcastError(f"histogram bins: expected an integer from 1 to 100000, got {bins!r}")
    data = sample_voxels(volume.data, 500_000)
    return np.histogram(data, bins=int(bins))


# ---- slices --------------------------------------------------------------------------------------
def set_cursor(state: ViewerState, ijk) -> None:
    """Move the crosshair to voxel ``ijk`` (clamped into the volume)."""
    if state.volume is None:
        return
    shape = np.array(state.volume.data.shape[:3])
    ijk = np.array(_floats("cursor", ijk))
    if ijk.shape != (3,):
        raise TagcastError(f"cursor: expected three voxel indices (i, j, k), got {ijk.tolist()}")
    # clip as floats first: 2**70 or 1e300 must not overflow the integer conversion
    state.cursor = np.clip(ijk, 0, shape - 1).astype(int)


def scroll_slice(state: ViewerState, view: str, steps: int) -> None:
    """Mouse wheel over a slice view: move that view's plane by ``steps`` voxels."""
    axis = slices.fixed_axis(view)
    ijk = state.cursor.astype(float)
    ijk[axis] += _finite("slice steps", steps)
    set_cursor(state, ijk)


def set_window_level(state: ViewerState, window: float, level: float) -> None:
    # clamped to what any scanner's data can span: wider would only overflow the float32 slices
    state.window = min(max(_finite("window", window), 1e-3), 1e12)
    state.level = min(max(_finite("level", level), -1e12), 1e12)


def set_overlay(state: ViewerState, *, alpha: float | None = None, outline: bool | None = None,
                show: bool | None = None) -> None:
    if alpha is not None:
        state.overlay_alpha = float(np.clip(_finite("overlay opacity", alpha), 0.0, 1.0))
    if outline is not None:
        state.overlay_outline = bool(outline)
    if show is not None:
        state.show_overlay = bool(show)


def slice_image(state: ViewerState, view: str) -> np.ndarray | None:
    """The RGBA picture of one slice view for the current state (None without a volume)."""
    if state.volume is None:
        return None
    ids = state.labels.ids if (state.labels is not None and state.show_overlay) else None
    table = None
    if ids is not None:
        values = state.labels.values
        table = state.lut.rgba_array(values)
        table[~state.lut.focus_array(values)] = 0.0
    return slices.compose(state.volume.data, ids, table, view, state.cursor, window=state.window,
                          level=state.level, alpha=state.overlay_alpha, outline=state.overlay_outline,
                          crosshair=state.show_crosshair)


def pick_slice(state: ViewerState, view: str, u: float, v: float, *, add: bool = False):
    """Click at normalised (u, v) in a slice image: moves the crosshair there and selects the
    object under it (background clears the selection).  Returns the file label value or None."""
    if state.volume is None:
        return None
    shape = state.volume.data.shape[:3]
    rc = slices.uv_to_pixel(view, _finite("pick u", u), _finite("pick v", v), shape)
    if rc is None:
        return None
    index = int(state.cursor[slices.fixed_axis(view)])
    ijk = slices.slice_to_voxel(view, rc[0], rc[1], index, shape)
    set_cursor(state, ijk)
    value = None
    if state.labels is not None:
        c = int(state.labels.ids[ijk])
        value = int(state.labels.values[c]) if c else None
    select(state, value, add=add)
    return value


def pick_3d(state: ViewerState, value, *, add: bool = False) -> None:
    """The renderer reported ``value`` under the mouse in the 3D view: select its row and move
    the crosshair onto that object, so the slice views show it (the 3D and slice views stay
    linked)."""
    select(state, None if value is None else int(value), add=add)
    if value is not None:
        anchor = object_anchor(state, value)
        if anchor is not None:
            state.cursor = anchor[1].astype(int)


def cursor_world(state: ViewerState) -> np.ndarray | None:
    """RAS millimetre position of the crosshair voxel (None without a volume)."""
    if state.volume is None:
        return None
    return (np.asarray(state.volume.affine, float) @ np.append(state.cursor.astype(float), 1.0))[:3]


def project(state: ViewerState, world, width: float, height: float):
    """Screen position (x right, y down, in a ``width``×``height`` view) of a world point, or None
    behind the camera."""
    width, height = _finite("view width", width), _finite("view height", height)
    if width <= 0 or height <= 0:
        return None  # an empty view shows nothing
    cam = state.camera
    clip = cam.projection_matrix(width / height) @ cam.view_matrix() @ np.append(world, 1.0)
    if clip[3] <= 1e-9:
        return None
    ndc = clip[:3] / clip[3]
    return (ndc[0] + 1) / 2 * width, (1 - ndc[1]) / 2 * height


# ---- keys ----------------------------------------------------------------------------------------
KEY_VIEWS = {"1": "anterior", "2": "posterior", "3": "left", "4": "right", "5": "superior",
             "6": "inferior", "a": "anterior", "p": "posterior", "l": "left", "r": "right",
             "s": "superior", "i": "inferior"}


def key(state: ViewerState, name: str, *, ctrl: bool = False, shift: bool = False) -> bool:
    """Keyboard shortcut by key name ('1'…'6', 'a', 'p', 'l', 'r', 's', 'i', 'home', 'f12',
    'tab', 'z', 'y', 'escape'); returns True when the key did something."""
    name = name.lower()
    if ctrl and name == "z":
        return redo(state) if shift else undo(state)
    if ctrl and name == "y":
        return redo(state)
    if ctrl:
        return False
    if name in KEY_VIEWS:
        set_view(state, KEY_VIEWS[name])
        return True
    if name in ("home", "0"):
        reset_view(state)
        return True
    if name in ("f12", "f2"):
        state.screenshot_requests.append(None)
        return True
    if name in ("tab", "h"):
        state.panel_visible = not state.panel_visible
        return True
    present = sorted(state.selection & set(state.object_values())) if state.labels is not None else []
    if name == "c" and present:
        centre_on(state, present[0])
        return True
    return False
