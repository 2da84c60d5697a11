"""Checks every loader runs, so bad input becomes one clear :class:`TagcastError` line.

The messages always name the file, say what is wrong and what to do.  ``wrap_read_errors``
turns whatever a format library raises (nibabel, pydicom, pynrrd, tifffile, PIL, zlib,
EOFError, struct/Value errors from a corrupt header …) into such a line, keeping the original
exception as ``__cause__`` so ``--debug`` still shows the traceback.
"""

from __future__ import annotations

import contextlib
import errno
import logging
import os
import warnings as _pywarnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tagcast.errors import TagcastError

#: gzip cannot expand data by more than ~1032×; a header claiming more is corrupt.
MAX_GZIP_RATIO = 1100


@dataclass
class RawImage:
    """What a format reader hands back before canonicalisation.

    ``data`` is in the file's axis order (3D) or image order (2D: rows, cols[, channels]);
    ``affine`` maps those indices to RAS mm (for 2D images: the plane affine).
    """

    data: np.ndarray
    affine: np.ndarray
    source_orientation: str | None = None  # None: derive from the affine
    is_2d: bool = False
    spacing_2d: tuple[float, float] | None = None
    metadata: dict = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)


def check_path(path) -> Path:
    """The path as a Path; TagcastError when it is missing or an empty file."""
    p = Path(path).expanduser()
    if not p.exists():
        hint = " (is the path right? relative paths start from the current folder)"
        raise TagcastError(f"no such file or folder{hint}", path=p)
    if not p.is_dir() and not p.is_file():    # a FIFO would block the read forever, a device never end
        raise TagcastError("is not a regular file (a pipe, socket or device); give a file or "
                           "folder", path=p)
    if not os.access(p, os.R_OK):
        raise TagcastError("cannot read it: permission denied (check its owner and mode, "
                           "e.g. chmod u+r)", path=p)
    if p.is_file() and p.stat().st_size == 0:
        raise TagcastError("the file is empty (0 bytes); was the download or export cut short?", path=p)
    return p


@contextlib.contextmanager
def wrap_read_errors(path, what: str):
    """Re-raise any exception from a format library as a one-line TagcastError."""
    try:
        yield
    except TagcastError:
        raise
    except MemoryError as err:
        raise TagcastError(f"not enough memory to read this {what} file (the header may be corrupt, "
                           "or the volume is too large; crop or downsample it)", path=path) from err
    except FileNotFoundError as err:
        missing = err.filename or "a file it refers to"
        raise TagcastError(f"cannot read this {what} file: {missing} is missing", path=path) from err
    except Exception as err:  # noqa: BLE001 - libraries raise anything on corrupt bytes
        if isinstance(err, OSError) and err.errno == errno.ENOMEM:   # mapping failed: memory
            raise TagcastError(f"not enough memory to map or read this {what} file (a memory "
                               "limit such as ulimit -v, or the volume is too large); raise the "
                               "limit or crop/downsample the volume", path=path) from err
        raise _unreadable(path, what, err) from err


def _unreadable(path, what: str, err: BaseException) -> TagcastError:
    reason = " ".join(str(err).split()) or type(err).__name__
    if len(reason) > 200:
        reason = reason[:200] + "…"
    import zlib

    # a cut-off or damaged .gz: say so as the uncompressed reader does ("truncated: the header
    # says N bytes ..."), not as a Python exception ("EOFError: Compressed file ended before ...")
    if isinstance(err, EOFError) and "compressed file ended" in reason.lower():
        return TagcastError("truncated: the compressed data stops before its end (an interrupted "
                            "copy or download?); re-export or re-download the file", path=path)
    if isinstance(err, zlib.error):
        return TagcastError(f"the compressed data is damaged (zlib: {reason}); re-export or "
                            "re-download the file", path=path)
    # fewer voxel bytes than the header's sizes: pynrrd ("Size of the data does not equal the
    # product of all the dimensions: 9216-8869=347"; numpy's "buffer size must be a multiple of
    # element size" on a cut gzip NRRD), a memory map past the end (.npy, TIFF)
    if any(s in reason for s in ("does not equal the product of all the dimensions",
                                 "buffer size must be a multiple of element size",
                                 "mmap length is greater than file size")):
        return TagcastError("truncated: the file holds fewer voxel bytes than its header says; "
                            "re-export or re-download the file", path=path)
    article = "an" if what[:1].lower() in "aeiou" else "a"
    return TagcastError(f"cannot read this as {article} {what} file ({type(err).__name__}: {reason}); "
                        "the file is corrupt, truncated or not in this format", path=path)


_LIBRARY_LOGGERS = ("tifffile", "pydicom", "nibabel", "nrrd", "PIL")


@contextlib.contextmanager
def quiet_libraries():
    """Silence format libraries' own warnings and log records while reading.

    tifffile and pydicom log/warn about every odd tag; on a corrupt file that is a screenful on
    stderr before our one-line error.  What matters reaches the user as a TagcastError or as an
    entry in ``metadata["warnings"]``.
    """
    saved = []
    for name in _LIBRARY_LOGGERS:
        logger = logging.getLogger(name)
        saved.append((logger, logger.level))
        logger.setLevel(logging.CRITICAL + 1)
    try:
        with _pywarnings.catch_warnings():
            _pywarnings.simplefilter("ignore")
            yield
    finally:
        for logger, level in saved:
            logger.setLevel(level)


def check_claimed_size(path, nbytes: int, available: int, *, compressed: bool) -> None:
    """Refuse a header that claims more voxel bytes than the file can possibly hold.

    Runs before the data is read, so a corrupt header cannot trigger a giant allocation.
    """
    if compressed:
        if nbytes > MAX_GZIP_RATIO * max(available, 1) + 4096:
            raise TagcastError(f"the header claims {nbytes} bytes of voxel data, more than a "
                               f"{available}-byte compressed file can hold; the file is corrupt",
                               path=path)
    elif nbytes > available:
        raise TagcastError(f"truncated: the header says {nbytes} bytes of voxel data but only "
                           f"{max(available, 0)} are there; re-export or re-download the file",
                           path=path)


def squeeze_to_spatial(data: np.ndarray, path, *, allow_2d: bool = False) -> np.ndarray:
    """Drop singleton axes beyond the third; reject 1D, and 4D+ with a real 4th axis.

    With ``allow_2d`` a 2D array passes unchanged; otherwise it is an error too.
    """
    while data.ndim > 3 and data.shape[-1] == 1:
        data = data[..., 0]
    if data.ndim > 3:
        raise TagcastError(f"the data has {data.ndim} dimensions (shape {_shape(data.shape)}); "
                           "tagcast shows one 3D volume: extract a single time point, echo or "
                           "channel first", path=path)
    if data.ndim < 2 or (data.ndim == 2 and not allow_2d):
        raise TagcastError(f"the data is {data.ndim}D (shape {_shape(data.shape)}); "
                           "a 3D volume (or a 2D image) is needed", path=path)
    if 0 in data.shape:
        raise TagcastError(f"the data has an empty axis (shape {_shape(data.shape)})", path=path)
    return data


def check_affine(affine: np.ndarray, path) -> None:
    """TagcastError unless the voxel→mm affine is finite and invertible (no zero voxel size)."""
    aff = np.asarray(affine, float)
    if aff.shape != (4, 4) or not np.all(np.isfinite(aff)):
        raise TagcastError("the file's voxel-to-world transform is not finite (corrupt header); "
                           "fix its spacing/orientation fields", path=path)
    lengths = np.sqrt((aff[:3, :3] ** 2).sum(axis=0))
    if np.any(lengths < 1e-9) or abs(np.linalg.det(aff[:3, :3])) < 1e-12 * np.prod(lengths):
        raise TagcastError("the file's voxel-to-world transform is degenerate (a zero voxel size or "
                           "parallel axes); fix its spacing/orientation fields", path=path)


def check_finite(data: np.ndarray, path) -> None:
    """TagcastError when floating-point data holds NaN or ±Inf (they would poison the rendering).

    Checked slab by slab across the slowest memory axis (:func:`tagcast.model.layout.slabs`),
    stopping at the first slab with a non-finite value: the scratch is one slab's bool mask,
    never a whole-volume one, and a memory-mapped file's pages are released after each slab
    (a 1 GB float32 map cost +250 MB for ``np.isfinite`` of the whole array).  The message
    names the first non-finite voxel found, in the array's own (file) order.
    """
    if data.dtype.kind not in "fc":
        return
    from tagcast.model import layout
    from tagcast.model.volume import file_mapping, release_pages

    arr = np.asarray(data)
    if arr.ndim == 0:
        arr = arr.reshape(1)
    mapped = file_mapping(arr) is not None
    for box in layout.slabs(arr.shape, layout.slow_axis(arr), layout.SLAB_VOXELS):
        slab = arr[box]
        finite = np.isfinite(slab)
        if not finite.all():
            where = np.unravel_index(int(np.argmin(finite.reshape(-1))), slab.shape)
            _raise_not_finite(slab[where], tuple(int(b.start or 0) + int(i)
                                                 for b, i in zip(box, where)), path)
        del finite
        if mapped:
            release_pages(arr)


def _raise_not_finite(value, index: tuple, path) -> None:
    kind = "NaN" if np.isnan(value) else "an infinite value"
    at = ", ".join(map(str, index))
    raise TagcastError(f"the data contains {kind} (first found at voxel [{at}], 0-based, in the "
                       "file's array order) and NaN/±Inf voxels cannot be shown; replace them "
                       "with a finite value (e.g. numpy.nan_to_num) and save again", path=path)


def _shape(shape) -> str:
    return "×".join(str(int(s)) for s in shape)
