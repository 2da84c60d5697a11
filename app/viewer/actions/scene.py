"""Opening a scene in the viewer: a volume with its labels and LUT, its first window/level, camera
and transfer function; replacing the labels (undoable). (A section of the panel's actions:
:mod:`tagcast.viewer.actions`.)"""

from __future__ import annotations

import numpy as np
from tagcast.errors import TagcastError
from tagcast.model.camera import OrbitCamera
from tagcast.model.labels import LabelVolume
from tagcast.model.lut import LookupTable
from tagcast.model.state import Edit, ViewerState
from tagcast.model.volume import Volume, sample_voxels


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
    complete_lut(state)
    state.camera = OrbitCamera.framing(volume.affine, volume.data.shape)
    state.cursor = np.array(volume.data.shape[:3]) // 2
    state.window, state.level = default_window_level(volume)
    from tagcast.model.render_settings import (
        ct_transfer_function,
        transfer_function_for_range,
    )

    lo, hi = volume.value_range()
    tf = ct_transfer_function() if looks_like_ct(volume) else transfer_function_for_range(lo, hi)
    state.settings = state.settings.replace(transfer_function=tf)
    state.selection = set()
    state.history.clear()
    state.volume_revision += 1
    state.labels_changed(None)
    take_saved_seeds(state, labels)


def take_saved_seeds(state: ViewerState, labels: LabelVolume | None) -> None:
    """Grow seeds saved with a segmentation (``labels.metadata["seeds"]``, a ``.seg.nrrd``'s
    seed layer) become the editor's seed layer."""
    seeds = None if labels is None else labels.metadata.pop("seeds", None)
    if seeds is None or tuple(seeds.shape) != tuple(labels.ids.shape):
        return
    from tagcast.viewer.editor.state import choose_listed_object, editor, mark_opened, seeds_touched

    ed = editor(state)
    ed.seeds = _seed_layer(seeds)
    seeds_touched(ed, None)
    ed.seeds_wiped += 1
    mark_opened(ed, labels.values)      # the objects are as saved: the next Grow keeps them
    choose_listed_object(state)         # the Edit tab's menus name one, as after New object


def _seed_layer(seeds: np.ndarray) -> np.ndarray:
    """The editor's copy of a saved seed layer (int32, int64 when its values need it), written
    only where seeds are: the rest stays untouched zero pages (``np.abs(seeds)`` and ``astype``
    wrote 4 + 2 GB for a 1 GB CT's int64 layer)."""
    lo, hi = int(seeds.min(initial=0)), int(seeds.max(initial=0))
    out = np.zeros(seeds.shape, np.int32 if max(-lo, hi) < 2**31 else np.int64)
    where = np.nonzero(seeds)
    out[where] = seeds[where]
    return out


def complete_lut(state: ViewerState) -> None:
    """Give every label value a LUT row (default colour) so the table lists all objects."""
    if state.labels is None:
        return
    if state.lut.add_missing(state.labels.values, state.settings.background):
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


_FILE_SEEDS = object()   # replace_labels' default: the seed layer the label file brings, if any


def replace_labels(state: ViewerState, labels: LabelVolume, lut: LookupTable | None = None,
                   description: str = "replace labels", *, seeds=_FILE_SEEDS) -> None:
    """Replace the label volume (segmentation result, another label file); undoable.  The seeds
    come with it: the file's seed layer (a ``.seg.nrrd``'s, when it has one), or ``seeds`` (an
    autosave's layer; None: no seeds).  A step that changed the seed layer keeps each side's
    layer, so undo and redo put the seeds (and the cut markers in them) back with the labels."""
    if state.volume is not None and tuple(labels.ids.shape) != tuple(state.volume.data.shape[:3]):
        raise TagcastError(f"labels have shape {labels.ids.shape} but the volume has "
                           f"{state.volume.data.shape}; open labels made for this volume", path=labels.path)
    from tagcast.viewer.editor.state import editor

    before = (state.labels, state.lut.copy())
    seeds_before = editor(state).seeds
    new_lut = lut.copy() if lut is not None else LookupTable.for_labels(labels)
    state.labels = labels
    state.lut = new_lut
    complete_lut(state)
    state.lut.revision = max(state.lut.revision, before[1].revision) + 1
    state.selection &= set(state.object_values())
    state.labels_changed(None)
    if seeds is _FILE_SEEDS:
        take_saved_seeds(state, labels)
    else:
        set_seed_layer(state, seeds)
    after = (labels, state.lut.copy())
    seeds_after = editor(state).seeds
    if seeds_after is not seeds_before:
        before, after = (*before, seeds_before), (*after, seeds_after)
    dropped = state.history.dropped
    state.history.push(Edit("labels", description, before, after))
    if state.history.dropped != dropped:
        state.status = state.history.drop_note


def set_seed_layer(state: ViewerState, seeds: np.ndarray | None) -> None:
    """Make ``seeds`` the editor's whole seed layer (None: no seeds) — a restore, an undo."""
    from tagcast.viewer.editor.state import editor, seeds_touched

    ed = editor(state)
    ed.seeds = seeds
    seeds_touched(ed, None)
    ed.seeds_wiped += 1


def reader_warnings(volume) -> str:
    """What the reader noticed about the scan (``metadata['warnings']``: slices interpolated over
    a gap, a sheared series, qform and sform apart, …) as one status line, '' when nothing —
    said when it is opened, as ``tagcast info`` says it."""
    warnings = (getattr(volume, "metadata", None) or {}).get("warnings") or []
    return "; ".join(str(w) for w in warnings)


def show_opened(state: ViewerState, opened, lut: LookupTable | None = None) -> None:
    """Show an :class:`~tagcast.scene_open.OpenedScene` — ``tagcast view FILE`` and the File tab
    alike: its first level becomes the scene (checked first: a 2D image is refused), and the
    frame's refiner takes its refinement and level indicator from ``state.opened_scene``."""
    load_scene(state, opened.volume, opened.labels, lut)
    state.opened_scene = opened
    if opened.labels is not None and opened.refinement is None:   # (not a brick-cache level)
        from tagcast.viewer.actions.files import remember_opened_labels

        remember_opened_labels(state, opened.labels)    # --labels FILE: saved back to it
    from tagcast.viewer.fine_levels import for_opened

    state.multiscale = for_opened(opened)   # a brick-cache scene's finer levels, for the slices
