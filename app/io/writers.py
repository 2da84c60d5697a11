"""Atomic writers for labels and volumes: NIfTI, NRRD (3D) and PNG (2D).

Nothing is ever half-written: the data goes to a hidden temporary file in the target folder,
which replaces the target with ``os.replace`` only once it is complete (same folder, so the
rename is atomic).  On failure the temporary file is removed and an existing target is untouched.
An existing target is only replaced with ``force=True`` (the CLI's ``--force``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tagcast.io.atomic import atomic_write  # noqa: F401 - re-exported (app.io.writers.atomic_write)
from tagcast.errors import TagcastError
from tagcast.model.labels import LabelVolume
from tagcast.model.volume import Volume

WRITE_SUFFIXES = (".nii.gz", ".nii", ".nrrd", ".png")


def smallest_int_dtype(lo: int, hi: int) -> np.dtype:
    """The smallest integer dtype holding every value in [lo, hi] (unsigned preferred).

    >>> smallest_int_dtype(0, 300), smallest_int_dtype(-3, 70000)
    (dtype('uint16'), dtype('int32'))
    """
    for name in ("uint8", "int8", "uint16", "int16", "uint32", "int32", "int64"):
        info = np.iinfo(name)
        if info.min <= lo and hi <= info.max:
            return np.dtype(name)
    raise TagcastError(f"label values {lo}..{hi} do not fit a 64-bit integer")


def write_kind(path) -> str:
    """"nifti", "nrrd" or "png" from the file name; TagcastError for anything else."""
    name = Path(path).name.lower()
    for suffix, kind in ((".nii.gz", "nifti"), (".nii", "nifti"), (".nrrd", "nrrd"), (".png", "png")):
        if name.endswith(suffix):
            return kind
    raise TagcastError("cannot tell the output format from the name; end it with .nii.gz, "
                       ".nii or .nrrd (or .png for 2D)", path=path)


def write_labels(labels: LabelVolume, path, *, force: bool = False) -> Path:
    """Write labels in their FILE values (``labels.original()``), smallest fitting integer dtype.

    3D labels → NIfTI (``.nii``/``.nii.gz``) or NRRD (``.nrrd``) with the labels' RAS affine;
    2D labels → PNG (8 or 16 bit, non-negative values).  Returns the written path.
    """
    kind = write_kind(path)
    values = np.asarray(labels.values, dtype=np.int64)
    dtype = smallest_int_dtype(int(values.min()), int(values.max()))
    data = values.astype(dtype)[labels.ids]
    if labels.ids.ndim == 2:
        if kind != "png":
            raise TagcastError("2D labels are written as PNG; use a .png name", path=path)
        if dtype not in (np.uint8, np.uint16):
            raise TagcastError(f"label values {values.min()}..{values.max()} do not fit a 16-bit "
                               "PNG (0..65535)", path=path)
        from tagcast.io.image2d import write_png
        return atomic_write(path, lambda tmp: write_png(data, tmp), force=force)
    return _write_3d(kind, data, labels.affine, path, force)


def write_volume(volume: Volume, path, *, force: bool = False) -> Path:
    """Write a volume's data with its RAS affine (NIfTI/NRRD), or a 2D uint8/uint16 image as PNG."""
    kind = write_kind(path)
    data = np.asarray(volume.data)
    if data.dtype == bool:
        data = data.astype(np.uint8)
    if volume.is_2d:
        if kind != "png" or not (data.dtype == np.uint8 or (data.dtype == np.uint16 and data.ndim == 2)):
            raise TagcastError(f"a 2D {data.dtype} image is written as PNG (uint8, or uint16 grey)",
                               path=path)
        from tagcast.io.image2d import write_png
        return atomic_write(path, lambda tmp: write_png(data, tmp), force=force)
    return _write_3d(kind, data, volume.affine, path, force)


def _write_3d(kind: str, data: np.ndarray, affine, path, force: bool) -> Path:
    if data.ndim != 3:
        raise TagcastError(f"expected 3D data, got shape {data.shape}", path=path)
    if kind == "png":
        raise TagcastError("PNG holds 2D images only; use .nii.gz or .nrrd for 3D", path=path)
    if kind == "nifti":
        from tagcast.io.nifti import write
    else:
        from tagcast.io.nrrd_io import write
    return atomic_write(path, lambda tmp: write(data, affine, tmp), force=force)
