"""NumPy arrays (.npy, .npz).

A bare array has no geometry: a 3D array is taken as already in (x, y, z) RAS order with 1 mm
voxels (a warning says so); a 2D array is a grey 2D image.  An ``.npz`` may carry the geometry
itself: keys ``spacing`` (3 floats) or ``affine`` (4×4, voxel → RAS mm) beside the data array
(``data``, ``volume``, ``image``, ``labels`` or the only other array).
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from tagcast.errors import TagcastError
from tagcast.io.image2d import to_2d_image
from tagcast.io.validation import RawImage, check_claimed_size, squeeze_to_spatial, wrap_read_errors

_DATA_KEYS = ("data", "volume", "image", "labels", "arr_0")
_GEOMETRY_WARNING = ("NumPy arrays carry no geometry: assumed axes x, y, z in RAS order and "
                     "1 mm voxels")


def read(path: Path) -> RawImage:
    """Read ``.npy`` (memory-mapped copy-on-write, so a lying header cannot allocate and a big
    array is read only where it is used; edits stay in memory) or ``.npz`` (read whole)."""
    with wrap_read_errors(path, "NumPy"):
        if _is_zip(path):
            return _read_npz(path)
        with open(path, "rb") as fh:
            _refuse_objects(fh, "the array", path)   # a memory map cannot say why it fails
        arr = np.load(str(path), mmap_mode="c", allow_pickle=False)
    return _from_array(path, arr, None, None)


def _refuse_objects(fh, what: str, path: Path) -> tuple:
    """Read a ``.npy`` header from ``fh``; ``(shape, dtype)``, or TagcastError for an array of
    Python objects (never unpickled)."""
    version = np.lib.format.read_magic(fh)
    read_header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                   else np.lib.format.read_array_header_2_0)
    shape, _, dtype = read_header(fh)
    if dtype.hasobject:
        raise TagcastError(f"{what} holds Python objects (dtype {dtype}), not numbers; save a "
                           "numeric array", path=path)
    return shape, dtype


def _read_npz(path: Path) -> RawImage:
    with zipfile.ZipFile(str(path)) as zf:
        infos = {i.filename[:-4] if i.filename.endswith(".npy") else i.filename: i
                 for i in zf.infolist()}
        if not infos:
            raise TagcastError("the .npz archive is empty", path=path)
        names = [k for k in infos if k not in ("spacing", "affine")]
        key = next((k for k in _DATA_KEYS if k in names), names[0] if len(names) == 1 else None)
        if key is None:
            raise TagcastError(f"the .npz holds several arrays ({', '.join(sorted(names))}); "
                               f"name the volume one of {', '.join(_DATA_KEYS[:4])}", path=path)
        arrays = {}
        for k in [key] + [g for g in ("spacing", "affine") if g in infos]:
            with zf.open(infos[k]) as fh:
                shape, dtype = _refuse_objects(fh, f"array {k!r}", path)
                nbytes = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
                check_claimed_size(path, nbytes, infos[k].file_size, compressed=False)
            with zf.open(infos[k]) as fh:
                arrays[k] = np.lib.format.read_array(fh, allow_pickle=False)
    return _from_array(path, arrays[key], arrays.get("spacing"), arrays.get("affine"))


def _from_array(path: Path, arr: np.ndarray, spacing, affine) -> RawImage:
    if arr.dtype.hasobject or arr.dtype.kind not in "biuf":
        raise TagcastError(f"array of dtype {arr.dtype} is not numeric image data", path=path)
    arr = squeeze_to_spatial(arr, path, allow_2d=True)
    if arr.ndim == 2:
        raw = to_2d_image(path, arr)
        raw.metadata["format"] = "NumPy"
        return raw
    warnings = []
    if affine is not None:
        aff = np.asarray(affine, float)
        if aff.shape != (4, 4) or not np.all(np.isfinite(aff)) or abs(np.linalg.det(aff[:3, :3])) < 1e-12:
            raise TagcastError(f"'affine' must be a finite invertible 4×4 matrix, got shape {aff.shape}",
                               path=path)
    elif spacing is not None:
        sp = np.asarray(spacing, float).ravel()
        if sp.shape != (3,) or not np.all(np.isfinite(sp)) or np.any(sp <= 0):
            raise TagcastError(f"'spacing' must be 3 positive numbers, got {sp.tolist()}", path=path)
        aff = np.diag(list(sp) + [1.0])
    else:
        aff = np.eye(4)
        warnings.append(_GEOMETRY_WARNING)
    meta = {"format": "NumPy", "source_dtype": str(arr.dtype)}
    return RawImage(data=arr, affine=aff, metadata=meta, warnings=warnings)


def _is_zip(path: Path) -> bool:
    with open(path, "rb") as fh:
        return fh.read(4) in (b"PK\x03\x04", b"PK\x05\x06")   # an empty archive: the latter
