"""A folder of per-structure binary masks (TotalSegmentator's default output) as one label volume.

TotalSegmentator writes ``segmentations/<structure>.nii.gz``, one binary NIfTI per class, all on
the scan's grid.  Each mask becomes one object named after its file (``liver.nii.gz`` →
"liver").  Label values: the value each mask's header keeps (``descrip`` = "tagcast label
value N", written by :func:`write`, so a folder tagcast wrote reads back with the values it was
written from); else, when every name is a TotalSegmentator "total" class, its class ID
(``liver`` → 5, the same values as TotalSegmentator's multi-label output, with its anatomical
colours); otherwise 1…N in file-name order with default colours.  Empty masks (TotalSegmentator
writes every class) add no object.  Masks on different grids, non-binary masks and overlapping
masks are errors naming the files (and, for overlaps, the voxel count).

:func:`write` does the reverse: one ``<name>.nii.gz`` per label, names from the LUT, each
mask keeping its label value in its header — or, with ``numbering="totalseg"``, none (the folder
then reads back in TotalSegmentator's numbering, as its own folders do).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tagcast.errors import TagcastError
from tagcast.io.geometry import format_affine, grids_match
from tagcast.io.validation import RawImage
from tagcast.model.lut import LookupTable, LutEntry, default_colour
from tagcast.wording import count as count_of

MASK_SUFFIXES = (".nii.gz", ".nii")
#: how a written mask's NIfTI ``descrip`` keeps its label value
VALUE_NOTE = "tagcast label value {}"
_VALUE_NOTE = re.compile(r"tagcast label value (-?\d{1,19})")
#: ``write(numbering=…)``: keep the labels' values, or leave TotalSegmentator's class IDs to the reader
MASK_NUMBERINGS = ("file", "totalseg")
_MAX_OVERLAPS_NAMED = 3


def mask_files(folder: Path) -> list[Path]:
    """The NIfTI files directly in ``folder`` (hidden files skipped), sorted by name.

    A mask name that is a broken link or a link loop is an error, not a mask silently left out."""
    names = [p for p in folder.iterdir() if not p.name.startswith(".")
             and p.name.lower().endswith(MASK_SUFFIXES)]
    for p in names:
        if p.is_symlink() and not p.exists():
            raise TagcastError(f"{p.name} is a broken link or a link loop; remove it or point it "
                               "at its mask", path=folder)
    return sorted((p for p in names if p.is_file()), key=lambda p: p.name.lower())


def is_mask_folder(folder: Path) -> bool:
    """True when a folder holds NIfTI files and no DICOM files (a DICOM series folder with a
    stray .nii.gz beside its slices is a DICOM folder)."""
    from tagcast.io.dicom import is_dicom_file

    try:
        if not mask_files(folder):
            return False
        others = [p for p in folder.iterdir() if p.is_file() and not p.name.startswith(".")
                  and not p.name.lower().endswith(MASK_SUFFIXES)]
    except OSError:
        return False
    return not any(is_dicom_file(p) for p in others[:64])


def structure_name(path: Path) -> str:
    """The structure name from a mask's file name: ``liver.nii.gz`` → ``liver``."""
    name = path.name
    for suffix in MASK_SUFFIXES:
        if name.lower().endswith(suffix):
            return name[: -len(suffix)]
    return name


def read(folder: Path) -> RawImage:
    """Read every mask in ``folder`` into one label array (file axis order) with a RAS affine.

    ``metadata["lut"]`` holds the names (and colours); ``metadata["masks"]`` lists, per file,
    its name, label value and voxel count.
    """
    files = mask_files(folder)
    if not files:
        raise TagcastError("holds no .nii/.nii.gz masks", path=folder)
    names = [structure_name(p) for p in files]
    _check_unique(names, files, folder)
    values = _stored_values(files) or _label_values(names)
    dtype = _label_dtype(values)
    labels = flat = shape = affine = None
    overlaps: dict[tuple[int, int], int] = {}
    counts = []
    for path, name, value, mask in zip(files, names, values, map(_load_mask, files)):
        if labels is None:  # the first mask sets the grid
            shape, affine, warnings = mask.shape, mask.affine, list(mask.warnings)
            # x fastest, like the masks' own voxels: flat indices agree, nothing is copied
            labels = np.zeros(shape, dtype, order="F")
            flat = labels.ravel(order="K")
        _check_grid(mask, path, shape, affine, files[0])
        _check_binary(mask.inside, path)
        previous = flat[mask.idx]
        taken = previous[previous != 0]
        if taken.size:
            for other, n in zip(*np.unique(taken, return_counts=True)):
                overlaps[(int(other), value)] = int(n)
        flat[mask.idx] = value
        counts.append(int(mask.idx.size))
    if overlaps:
        _raise_overlaps(overlaps, dict(zip(values, names)), folder)
    meta = {"format": "mask folder", "source_dtype": str(labels.dtype),
            "masks": [{"file": p.name, "name": n, "value": v, "voxels": c}
                      for p, n, v, c in zip(files, names, values, counts)],
            "lut": _lut_of(names, values, counts)}
    return RawImage(data=labels, affine=affine, metadata=meta, warnings=warnings)


@dataclass
class _Mask:
    """One mask file reduced to what the merge needs: its grid and its non-zero voxels."""

    shape: tuple
    affine: np.ndarray
    warnings: list
    idx: np.ndarray       # flat indices (x fastest) of the non-zero voxels
    inside: np.ndarray    # their values (a binary mask: all equal)


def _load_mask(path: Path) -> _Mask:
    """Read one mask; keep only its non-zero voxels (masks are small organs in a big grid)."""
    from tagcast.io import nifti

    raw = nifti.read(path)
    if raw.data.ndim != 3:
        return _Mask(raw.data.shape, raw.affine, raw.warnings, np.zeros(0, np.intp), np.zeros(0))
    voxels = np.asfortranarray(raw.data).ravel(order="K")
    idx = np.flatnonzero(voxels)
    return _Mask(raw.data.shape, raw.affine, raw.warnings, idx, voxels[idx])


def _check_unique(names, files, folder) -> None:
    seen: dict[str, Path] = {}
    for name, path in zip(names, files):
        key = name.lower()
        if key in seen:
            raise TagcastError(f"two masks are named {name!r}: {seen[key].name} and {path.name}; "
                               "keep one", path=folder)
        seen[key] = path


def _stored_values(files: list[Path]) -> list[int] | None:
    """The label values the masks' headers keep (written by :func:`write`), or None unless every
    mask keeps one and they are distinct and non-zero (then the names decide, as for
    TotalSegmentator's own folders)."""
    import nibabel as nib

    values = []
    for path in files:
        try:
            note = bytes(nib.load(str(path)).header["descrip"]).split(b"\0")[0].decode("latin-1")
        except Exception:               # noqa: BLE001 - read properly (with its error) later
            return None
        m = _VALUE_NOTE.fullmatch(note.strip())
        if m is None:
            return None
        values.append(int(m.group(1)))
    if 0 in values or len(set(values)) != len(values) \
            or not -2 ** 63 <= min(values) <= max(values) < 2 ** 63:
        return None
    return values


def _label_dtype(values: list[int]) -> np.dtype:
    from tagcast.model.labels import smallest_int_dtype

    return np.dtype(smallest_int_dtype(min(0, min(values)), max(values)))


def _label_values(names: list[str]) -> list[int]:
    """TotalSegmentator class IDs when every name is a "total" class, else 1…N."""
    from tagcast.model.lut_presets import totalseg_names

    by_name = {n: int(v) for v, n in totalseg_names().items()}
    if all(n in by_name for n in names):
        return [by_name[n] for n in names]
    if len(names) > 65535:
        raise TagcastError(f"{len(names)} masks; at most 65535 objects are supported")
    return list(range(1, len(names) + 1))


def _check_grid(mask: _Mask, path: Path, shape, affine, first: Path) -> None:
    if len(mask.shape) != 3:
        raise TagcastError(f"is not a 3D mask (shape {_fmt(mask.shape)}); a mask folder holds "
                           "one 3D binary NIfTI per structure", path=path)
    if not grids_match(mask.shape, mask.affine, shape, affine):
        raise TagcastError(
            f"is on a different grid from {first.name} (shape {_fmt(mask.shape)} affine "
            f"{format_affine(mask.affine)} vs {_fmt(shape)} {format_affine(affine)}); every mask "
            "of a folder must share the scan's grid: resample it or remove it", path=path)


def _check_binary(inside: np.ndarray, path: Path) -> None:
    """TagcastError if a mask's non-zero voxels hold more than one value."""
    if inside.size and inside.dtype != bool and np.any(inside != inside[0]):
        extra = np.unique(inside)[:4].tolist()
        raise TagcastError(f"is not a binary mask (non-zero values {extra}…); a mask folder "
                           "holds one structure per file: open a multi-label file with "
                           "--labels FILE instead", path=path)


def _raise_overlaps(overlaps: dict, name_of: dict, folder: Path) -> None:
    pairs = sorted(((n, name_of[a], name_of[b]) for (a, b), n in overlaps.items()), reverse=True)
    named = "; ".join(f"{a!r} and {b!r} share {count_of(n, 'voxel')}" for n, a, b in pairs[:_MAX_OVERLAPS_NAMED])
    extra = len(pairs) - _MAX_OVERLAPS_NAMED
    more = f" (and {count_of(extra, 'more pair', 'more pairs')})" if extra > 0 else ""
    raise TagcastError(f"overlapping masks: {named}{more}; tagcast shows one object per voxel: "
                       "remove the overlap from one of the masks", path=folder)


def _lut_of(names, values, counts) -> LookupTable:
    from tagcast.model.lut_presets import totalseg_colour, totalseg_names

    classes = set(totalseg_names().values())
    lut = LookupTable(name="mask folder")
    for name, value, count in zip(names, values, counts):
        if not count:
            continue
        rgba = totalseg_colour(name, value) if name in classes else default_colour(value)
        lut.entries[value] = LutEntry(value, name, rgba)
    return lut


# ---- writing ---------------------------------------------------------------------------------
_UNSAFE = re.compile(r"[^\w.+-]+")


def mask_file_names(values, lut: LookupTable | None) -> dict[int, str]:
    """``value → file name`` (``<name>.nii.gz``): the LUT's names made file-safe, unique."""
    out: dict[int, str] = {}
    used: set[str] = set()
    for v in values:
        v = int(v)
        entry = lut.entries.get(v) if lut is not None else None
        stem = _UNSAFE.sub("_", entry.name).strip("._") if entry is not None and entry.name else ""
        stem = stem or f"label_{v}"
        if stem.lower() in used:
            stem = f"{stem}_{v}"
        used.add(stem.lower())
        out[v] = stem + ".nii.gz"
    return out


def write(labels, folder, *, force: bool = False, lut: LookupTable | None = None,
          numbering: str = "file") -> Path:
    """Write one binary ``<name>.nii.gz`` (uint8 0/1) per object into the folder ``folder``.

    ``numbering="file"`` keeps each object's label value in its mask's header (``descrip``),
    so the folder reads back with the same values (1 liver, 2 spleen stay 1, 2);
    ``"totalseg"`` writes none, so the folder reads back in TotalSegmentator's class IDs (liver
    5, spleen 1) — refused before anything is written unless every object's name is a
    TotalSegmentator "total" class.

    The masks are written into a temporary folder beside it, which is then renamed onto
    ``folder`` (:func:`tagcast.atomic.atomic_write_folder`: readers never see half of the
    masks; an existing folder of masks is replaced only with ``force``, one holding other
    files never).  ``lut`` (else the labels' own ``metadata["lut"]``) gives the names; labels
    without one are ``label_<value>``.  An object with no voxels gets an empty mask (as
    TotalSegmentator writes them; the reader skips empty masks); the viewer's unused slots
    (deleted objects) get none.
    """
    from tagcast.io import nifti
    from tagcast.atomic import atomic_write_folder, check_writable_folder

    target = check_writable_folder(folder, force=force)
    values = mask_values(labels, target)
    table = lut if lut is not None else labels.metadata.get("lut")
    names = mask_file_names([v for _, v in values], table)
    check_numbering(numbering, names, target)

    from tagcast.io.source_grid import on_source_grid

    def write_masks(tmp: Path) -> None:
        for compact, value in values:
            mask = (labels.ids == compact).astype(np.uint8)
            # each mask on the input's own grid (as TotalSegmentator writes them)
            mask, affine, grid = on_source_grid(mask, labels.affine, labels.metadata)
            note = VALUE_NOTE.format(value) if numbering == "file" else ""
            nifti.write(mask, affine, tmp / names[value], grid=grid, description=note)

    return atomic_write_folder(target, write_masks, force=force)


def check_numbering(numbering: str, file_names: dict[int, str], target) -> None:
    """TagcastError unless ``numbering`` is one of :data:`MASK_NUMBERINGS` and, for
    ``"totalseg"``, every mask's name is a TotalSegmentator "total" class."""
    if numbering not in MASK_NUMBERINGS:
        raise TagcastError(f"unknown mask numbering {numbering!r}; use one of "
                           f"{', '.join(MASK_NUMBERINGS)}", path=target)
    if numbering == "totalseg":
        from tagcast.model.lut_presets import totalseg_names

        classes = set(totalseg_names().values())
        other = [n for n in file_names.values() if structure_name(Path(n)) not in classes]
        if other:
            raise TagcastError(
                f"TotalSegmentator numbering needs every object named as one of its classes; "
                f"{', '.join(other[:3])}{' …' if len(other) > 3 else ''} are not (name them "
                "with --lut totalseg or a LUT file, or keep the labels' own values)", path=target)


def mask_values(labels, target) -> list[tuple[int, int]]:
    """``[(compact ID, value), …]`` of the objects a mask folder of ``labels`` holds; one-line
    errors for 2D labels and labels without objects (checked before anything is written)."""
    if labels.ids.ndim != 3:
        raise TagcastError("a mask folder holds 3D masks; these labels are 2D", path=target)
    unused = set(labels.metadata.get("unused_values", ()))
    values = [(c, int(v)) for c, v in enumerate(labels.values.tolist())
              if c and int(v) not in unused]
    if not values:
        raise TagcastError("the labels hold no objects; a mask folder of no masks would not even "
                           "keep the grid: write .nii.gz or .seg.nrrd instead", path=target)
    return values


def _fmt(shape) -> str:
    return "×".join(str(int(s)) for s in shape)
