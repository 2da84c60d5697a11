"""Files from the panel: LUT files and presets, saving LUT and labels (never over a file without
the overwrite switch), reading a dropped or chosen path. (A section of the panel's actions:
:mod:`tagcast.viewer.actions`.)"""

from __future__ import annotations

import os
from contextlib import contextmanager
from dataclasses import replace

import numpy as np
from tagcast.errors import TagcastError
from tagcast.model.lut_files import preset_lut
from tagcast.model.state import Edit, RecentFiles, ViewerState
from tagcast.model.volume import Volume, sample_voxels
from tagcast.viewer.actions.lut import apply_entries
from tagcast.viewer.editor.state import reference
from tagcast.wording import count

LUT_SUFFIXES = (".json", ".ctbl", ".txt", ".lut", ".label")


def remember(state: ViewerState, path) -> None:
    state.recent = RecentFiles().add(str(path))


def load_lut_file(state: ViewerState, path) -> None:
    """Load a LUT (our JSON, Slicer colour table, ITK-SNAP label file); undoable.

    Entries for labels the file does not mention keep their current look."""
    from tagcast.model.lut_files import load_lut

    lut = load_lut(str(path))
    new = {int(v): replace(e) for v, e in lut.entries.items()}
    before = {v: (replace(state.lut.entries[v]) if v in state.lut.entries else None) for v in new}
    apply_entries(state, new)
    state.history.push(Edit("lut", f"load {os.path.basename(str(path))}", before, new))
    remember(state, path)


def apply_lut_preset(state: ViewerState, name: str) -> None:
    """Replace the table's look with a built-in preset (undoable; labels it lacks keep theirs)."""
    # the labels themselves: `totalseg` picks TotalSegmentator's CT or MR names by what fits
    lut = preset_lut(name, state.labels)
    new = {int(v): replace(e) for v, e in lut.entries.items()}
    before = {v: (replace(state.lut.entries[v]) if v in state.lut.entries else None) for v in new}
    apply_entries(state, new)
    # the table is now that preset's (its name says so: New object offers a TotalSegmentator
    # preset's classes the labels lack, as after `--lut totalseg`)
    state.lut.name = lut.name or state.lut.name
    state.history.push(Edit("lut", f"preset {name}", before, new))
    if lut.warnings:                 # names that do not fit the labels: said, not silent
        state.status = "; ".join(lut.warnings)


#: the panel's switch that allows replacing files (the GUI's --force): its label, as drawn next
#: to each Save button, and what its tooltip says it does
OVERWRITE_LABEL = "overwrite"
OVERWRITE_SWITCH = "overwrite existing files"


def refuse_overwrite(path, force: bool) -> None:
    """The GUI's own words for an existing output file (the writers' say --force, a CLI option);
    the switch is named as its checkbox reads."""
    if not force and os.path.lexists(str(path)):
        raise TagcastError(f"already exists; tick '{OVERWRITE_LABEL}' (next to the Save button) "
                           "to replace it, or choose another name", path=path)


def save_lut_file(state: ViewerState, path, force: bool = False) -> None:
    """Save the LUT (format from the suffix); refuses to overwrite unless ``force``."""
    from tagcast.model.lut_files import save_lut

    refuse_overwrite(path, force)
    save_lut(state.lut, str(path), force=force)
    state.status = f"saved {os.path.basename(str(path))}"


@contextmanager
def accepted_only(state: ViewerState):
    """While the body saves, the state holds the labels and lookup table from before a grow
    preview on show (the accepted work: a preview is not an edit until Accept); afterwards the
    preview is on show again.  Yields the status line's note about the preview ('' when none)."""
    ed = getattr(state, "editor", None)
    p = getattr(ed, "preview", None)
    if p is None or state.labels is not p.labels:     # no preview, or labels opened over it
        yield ""
        return
    from tagcast.viewer.editor.grow_preview import pending_values

    names = ", ".join(state.entry(v).name for v in pending_values(state)) or "the seeded objects"
    shown, shown_lut = state.labels, state.lut
    state.labels, state.lut = p.original, p.original_lut
    try:
        yield (f"; the grow preview of {names} on show is not in it (not accepted): "
               "Accept, then save again to keep it")
    finally:
        state.labels, state.lut = shown, shown_lut


def save_labels_file(state: ViewerState, path, force: bool = False) -> None:
    """Write the labels atomically (file values, the volume's grid); refuses to overwrite.  A
    grow preview on show is not written (:func:`accepted_only`; the status line says so)."""
    if state.labels is None:
        raise TagcastError("there are no labels to save", path=path)
    refuse_overwrite(path, force)
    from tagcast.io import write_labels

    seeds = getattr(state.editor, "seeds", None)     # a .seg.nrrd keeps them (a layer of its own)
    with accepted_only(state) as preview_note:
        written = write_labels(state.labels, str(path), force=force, lut=state.lut,  # names
                               like=state.volume, seeds=seeds)   # the image's own grid (issue 23)
    state.history.mark_saved()        # closing no longer asks (tagcast.viewer.close_prompt)
    remember_labels_file(state, written)
    name = os.path.basename(os.path.normpath(str(written)))
    if os.path.isdir(written):   # a mask folder (a name ending in /): say what it now holds
        masks = sum(1 for f in os.listdir(written) if f.endswith((".nii.gz", ".nii")))
        name = f"{name}/ ({count(masks, 'mask')})"
    state.status = f"saved {name}" + _names_left_out(state, str(written)) + preview_note


def remember_labels_file(state: ViewerState, written) -> None:
    """Note the file the labels were last saved to (the close prompt proposes it again), with
    the volume they belong to and the scene that was current then (a scene saved after it is
    the newer save)."""
    state.labels_file = (labels_file_name(written), _volume_key(state),
                         getattr(state, "scene_file", None))


def labels_file_name(path) -> str:
    """``path`` as the labels' file is remembered and compared: absolute, ``~`` expanded, and a
    mask folder (an existing folder, or a name typed with its slash) named with its slash."""
    text = str(path)
    out = os.path.abspath(os.path.expanduser(text))
    return out + os.sep if os.path.isdir(out) or text.endswith(("/", os.sep)) else out


def remember_opened_labels(state: ViewerState, labels) -> None:
    """Labels opened from one file (``tagcast view CT --labels work.seg.nrrd``, the File tab)
    are saved back to it: the Edit tab's save field holds it (Save replaces it with *overwrite*
    ticked, as a typed existing scene) and the close prompt proposes it and saves over it, as
    the open scene.  A folder (masks, an OME-Zarr's label image) is not proposed,
    nor a file shown at a coarser level than it holds (saving would write that level over it)."""
    from tagcast.io.writers import write_kind

    path = getattr(labels, "path", None)
    if not path or os.path.isdir(str(path)) or not writable(str(path)):
        return                  # a read-only file (the shared examples) is never proposed
    meta = getattr(labels, "metadata", None) or {}
    grid = meta.get("source_grid")
    if meta.get("pyramid_level") or meta.get("zarr_level") or (
            grid is not None and tuple(getattr(grid, "canonical_shape", labels.ids.shape))[:3]
            != tuple(labels.ids.shape)[:3]):
        return
    try:
        if write_kind(str(path)) == "mask-folder":
            return
    except TagcastError:                 # a format tagcast reads but does not write
        return
    remember_labels_file(state, path)


def writable(path: str) -> bool:
    """Whether ``path`` (a file, or a folder to write into) may be written: the process may
    write it **and** it is not marked read-only — no write bit at all, which root may still
    write through but which says the file is not to be changed."""
    import stat

    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return os.access(path, os.W_OK) and bool(mode & (stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))


def last_labels_file(state: ViewerState) -> str | None:
    """The file the open volume's labels were opened from or last saved to in this session
    (:func:`remember_opened_labels`, :func:`save_labels_file`), or None (none yet,
    another volume opened since, or a scene saved or opened after it)."""
    saved = getattr(state, "labels_file", None)
    if not saved or not _is_volume(saved[1], state):
        return None
    if getattr(state, "scene_file", None) is not saved[2]:
        return None                    # the scene was saved (or opened) since: it is the newer
    return saved[0]


def _volume_key(state: ViewerState):
    """The open volume, as :func:`last_labels_file` recognises it: its file (absolute), or for a
    volume with no file a reference to it — not ``id()``, which a later volume can reuse once
    this one is freed, and would then be offered this volume's labels file to save over."""
    vol = state.volume
    path = getattr(vol, "path", None) if vol is not None else None
    return os.path.abspath(str(path)) if path else reference(vol)


def _is_volume(key, state: ViewerState) -> bool:
    """Whether ``key`` (a :func:`_volume_key`) names the open volume."""
    if isinstance(key, str):
        return key == _volume_key(state)
    return callable(key) and key() is state.volume


def _names_left_out(state: ViewerState, path: str) -> str:
    """The status line's note when the file keeps the label values only (a NIfTI, NRRD or MHA
    file) but objects carry names of their own: reopened, they read 'label 5' (a .seg.nrrd
    keeps names and colours, a mask folder the names)."""
    if path.lower().endswith(".seg.nrrd") or os.path.isdir(path):
        return ""
    named = [v for v in state.object_values()
             if (e := state.lut.entries.get(v)) is not None and e.name and e.name != f"label {v}"]
    if not named:
        return ""
    return (f" (values only: the names of {count(len(named), 'object')} are not in this file; "
            "save as .seg.nrrd to keep names and colours)")


def read_path(current: Volume | None, path) -> tuple[str, object]:
    """Read what a dropped or chosen path opens, without touching any state (the loader calls it
    on its thread): ``("lut", path)`` for a LUT file (by suffix; read when applied), ``("labels",
    LabelVolume)`` for labels on ``current``'s grid (a .seg.nrrd or mask folder, or an integer
    file on the same grid), else ``("volume", Volume)``."""
    p = str(path)
    if p.lower().endswith(LUT_SUFFIXES):
        return "lut", p
    from tagcast.io import load_labels, load_volume
    from tagcast.io.dicom_seg import is_dicom_seg

    if current is not None and not current.is_2d and is_dicom_seg(p):
        return "labels", load_labels(p, like=current)    # a DICOM SEG: labels, never a scan
    vol = load_volume(p)
    same_file = current is not None and current.path is not None and \
        os.path.abspath(current.path) == os.path.abspath(p)
    label_format = vol.metadata.get("lut") is not None  # a .seg.nrrd or a mask folder
    if (current is not None and not same_file and not vol.is_2d
            and (label_format or (vol.data.shape == current.data.shape
                                  and vol.data.dtype.kind in "iub" and _looks_like_labels(vol.data)))):
        return "labels", load_labels(p, like=current)
    return "volume", vol


def _looks_like_labels(data: np.ndarray) -> bool:
    """Integer, non-negative, at most 512 distinct values (a subsample): labels, not a CT/MR."""
    sample = sample_voxels(data, 100_000)
    return bool(sample.min() >= 0) and len(np.unique(sample)) <= 512
