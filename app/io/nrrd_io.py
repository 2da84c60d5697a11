"""NRRD (.nrrd attached, .nhdr detached) via pynrrd.

Geometry comes from ``space`` + ``space directions`` + ``space origin``; LPS and LAS spaces are
converted to RAS.  Files without a space fall back to ``spacings`` (else 1 mm, with a warning);
their axes, like those of the non-anatomical spaces ``scanner-xyz`` and ``3D-right-handed``, are
read as left-posterior-superior — as ITK, SimpleITK and 3D Slicer read them, so an image and the
labels tagcast saves for it line up in those tools.  Written files use space
"right-anterior-superior" (the input's own space for labels on an NRRD's grid) with gzip encoding.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tagcast.errors import TagcastError
from tagcast.io.validation import RawImage, check_claimed_size, wrap_read_errors

# sign flips that turn coordinates of each NRRD space into RAS
_SPACE_TO_RAS = {
    "right-anterior-superior": (1, 1, 1), "ras": (1, 1, 1),
    "left-anterior-superior": (-1, 1, 1), "las": (-1, 1, 1),
    "left-posterior-superior": (-1, -1, 1), "lps": (-1, -1, 1),
}
#: spaces without anatomical meaning: read as LPS, as ITK does (its world is LPS)
_ASSUMED_LPS = ("scanner-xyz", "3d-right-handed")
_LPS = np.array([-1.0, -1.0, 1.0])
_LENGTH_TO_MM = {"mm": 1.0, "millimeter": 1.0, "millimeters": 1.0, "cm": 10.0, "m": 1000.0,
                 "um": 1e-3, "µm": 1e-3, "micron": 1e-3, "microns": 1e-3, "nm": 1e-6, "": 1.0}


def read(path: Path) -> RawImage:
    """Read an NRRD file into file axis order (index_order='F') with a RAS affine; attached raw
    data is memory-mapped (:func:`_map_raw`), everything else read into memory."""
    import nrrd
    import nrrd.reader

    from tagcast.progress import ProgressReader, current_hook

    with wrap_read_errors(path, "NRRD"):
        header = nrrd.read_header(str(path))
        _check_size(path, header, nrrd.reader)
        hook = current_hook()
        compressed = str(header.get("encoding", "")).lower() in ("gzip", "gz", "bzip2", "bz2")
        if hook is not None and compressed and "data file" not in header and "datafile" not in header:
            # attached compressed data: decompressed chunk by chunk through a progress reader
            import io

            with ProgressReader(open(path, "rb"), path, hook) as raw, io.BufferedReader(raw, 1 << 16) as fh:
                header = nrrd.read_header(fh)
                data = nrrd.read_data(header, fh, str(path), index_order="F")
                raw.finish()
        else:
            data = _map_raw(path, header, nrrd.reader)
            if data is None:
                data, header = nrrd.read(str(path), index_order="F")
    data, directions = _spatial_axes(path, data, header)
    affine, warnings = affine_from_header(path, header, directions, data.ndim)
    if data.ndim == 2:
        data = data[:, :, None]
    space = str(header.get("space", "")).lower()
    meta = {"format": "NRRD", "source_dtype": str(data.dtype), "nrrd_space": space or None}
    return RawImage(data=data, affine=affine, metadata=meta, warnings=warnings)


def affine_from_header(path: Path, header: dict, directions, ndim: int) -> tuple[np.ndarray, list[str]]:
    """RAS voxel→mm affine of the spatial axes from ``space``/``space directions``/``origin``.

    ``directions`` is the (ndim, 3) block of the spatial axes' rows (None when the header has
    none: then ``spacings``, else 1 mm, is assumed and a warning says so).  Also used by the
    ``.seg.nrrd`` reader, whose 4D files carry a non-spatial "list" axis first.
    """
    warnings: list[str] = []
    space = str(header.get("space", "")).lower()
    units = [str(u).lower() for u in header.get("space units", [])]
    scale = _LENGTH_TO_MM.get(units[0], None) if units else 1.0
    if scale is None:
        warnings.append(f"unknown space unit {units[0]!r}; assumed mm")
        scale = 1.0
    if directions is not None and space:
        if space in _SPACE_TO_RAS:
            flip = np.array(_SPACE_TO_RAS[space], float)
        elif space in _ASSUMED_LPS:
            flip = _LPS
            warnings.append(f"NRRD space {space!r} has no anatomical meaning; read as "
                            "left-posterior-superior, as ITK and 3D Slicer read it")
        else:
            raise TagcastError(f"unsupported NRRD space {space!r}; use right-anterior-superior "
                               "or left-posterior-superior", path=path)
        origin = np.asarray(header.get("space origin", np.zeros(3)), float)
        if origin.shape != (3,) or not np.all(np.isfinite(origin)):
            origin = np.zeros(3)
        affine = np.eye(4)
        affine[:3, :3] = (directions * flip[None, :]).T * scale
        affine[:3, 3] = origin * flip * scale
        return affine, warnings
    spacings = np.asarray(header.get("spacings", [np.nan] * ndim), float)[:ndim]
    if spacings.size != ndim or not np.all(np.isfinite(spacings)) or np.any(spacings <= 0):
        spacings = np.ones(ndim)
        warnings.append("the NRRD header has no space directions or spacings; assumed 1 mm "
                        "voxels along left-posterior-superior axes, as ITK and 3D Slicer do")
    else:
        warnings.append("the NRRD header has no space; its axes read as left-posterior-superior "
                        "with its spacings, as ITK and 3D Slicer read them")
    lps = np.diag(list(spacings * scale) + [1.0] * (4 - ndim))   # index → LPS mm, ITK's way
    return np.diag(np.r_[_LPS, 1.0]) @ lps, warnings


def write(data: np.ndarray, affine: np.ndarray, tmp_path: Path, *, grid=None) -> None:
    """Write ``data`` (3D, RAS grid) as gzip NRRD in space right-anterior-superior — or in the
    space of ``grid`` (a :class:`~tagcast.io.source_grid.SourceGrid` read from an LPS/LAS NRRD),
    so the output's space directions equal the input's."""
    import nrrd

    aff = np.asarray(affine, float)
    space = (grid.header.get("nrrd_space") if grid is not None else None) or ""
    space = {"ras": "right-anterior-superior", "las": "left-anterior-superior",
             "lps": "left-posterior-superior"}.get(space, space)
    if space not in _SPACE_TO_RAS:   # an NRRD read as LPS (no space or scanner-xyz): LPS again
        space = "left-posterior-superior" if grid is not None and grid.format == "NRRD" \
            else "right-anterior-superior"
    flip = np.array(_SPACE_TO_RAS[space], float)   # its own inverse: RAS -> that space
    header = {
        "space": space,
        "space directions": (aff[:3, :3] * flip[:, None]).T.copy(),
        "space origin": aff[:3, 3] * flip,
        "kinds": ["domain"] * 3,
        "space units": ["mm", "mm", "mm"],
        "encoding": "gzip",
    }
    nrrd.write(str(tmp_path), np.asarray(data), header, index_order="F")


def _map_raw(path: Path, header: dict, reader):
    """The voxels of an NRRD file with attached raw data, memory-mapped copy-on-write (as an
    uncompressed NIfTI is: nothing is read until used, edits stay in memory), in file axis order
    (x fastest: Fortran order); None for any other encoding or layout (read into memory)."""
    if str(header.get("encoding", "")).lower() != "raw" or "data file" in header \
            or "datafile" in header or int(header.get("line skip", 0) or 0) \
            or int(header.get("byte skip", 0) or 0):
        return None
    sizes = tuple(int(v) for v in header["sizes"])
    dtype = reader._determine_datatype(header)
    if not dtype.isnative:     # the kernels want native byte order: read (and swapped) instead
        return None
    nbytes = int(np.prod(sizes, dtype=np.int64)) * dtype.itemsize
    with open(path, "rb") as fh:
        reader.read_header(fh)
        offset = fh.tell()
    if nbytes == 0 or offset + nbytes != path.stat().st_size:
        return None
    return np.memmap(path, dtype=dtype, mode="c", offset=offset, shape=sizes, order="F")


def _check_size(path: Path, header: dict, reader) -> None:
    sizes = np.asarray(header.get("sizes", []), dtype=np.int64)
    if sizes.size == 0 or np.any(sizes <= 0):
        raise TagcastError(f"the NRRD header has invalid sizes {sizes.tolist()}", path=path)
    itemsize = reader._determine_datatype(header).itemsize
    nbytes = int(np.prod(sizes)) * itemsize
    data_path = path
    if "data file" in header or "datafile" in header:
        name = str(header.get("data file", header.get("datafile")))
        data_path = Path(name) if Path(name).is_absolute() else path.parent / name
        if not data_path.exists():
            raise TagcastError(f"the detached data file {data_path.name} it names is missing",
                               path=path)
    encoding = str(header.get("encoding", "raw")).lower()
    compressed = encoding not in ("raw",)
    if encoding in ("raw", "gzip", "gz", "bzip2", "bz2"):
        check_claimed_size(path, nbytes, data_path.stat().st_size, compressed=compressed)


def _spatial_axes(path: Path, data: np.ndarray, header: dict):
    """Return (data, directions) with non-spatial singleton axes dropped.

    ``directions`` is (ndim_spatial, 3) or None when the header has no space directions.
    """
    raw = header.get("space directions")
    if raw is None:
        return data, None
    dirs = np.asarray(raw, float)
    if dirs.ndim != 2 or dirs.shape[0] != data.ndim:
        raise TagcastError(f"'space directions' has {dirs.shape[0] if dirs.ndim == 2 else 0} rows "
                           f"for {data.ndim} axes", path=path)
    spatial = ~np.all(np.isnan(dirs), axis=1)
    for axis in np.flatnonzero(~spatial)[::-1]:
        if data.shape[axis] != 1:
            raise TagcastError(f"axis {axis} is a non-spatial axis of size {data.shape[axis]} "
                               "(vector, colour or time); tagcast needs one scalar 3D volume",
                               path=path)
        data = np.take(data, 0, axis=axis)
    dirs = dirs[spatial]
    if dirs.shape[1] != 3:
        if dirs.shape[1] == 2 and dirs.shape[0] == 2:  # a 2D image in a 2D space
            dirs = np.hstack([dirs, np.zeros((2, 1))])
        else:
            raise TagcastError(f"space dimension {dirs.shape[1]} is not supported (need 3)", path=path)
    if data.ndim == 2:
        dirs = np.vstack([dirs, np.cross(dirs[0], dirs[1]) / max(np.linalg.norm(dirs[0]), 1e-12)])
    if not np.all(np.isfinite(dirs)) or abs(np.linalg.det(dirs)) < 1e-12:
        raise TagcastError("'space directions' are degenerate (zero or parallel axes)", path=path)
    return data, dirs
