"""The in-memory contract every loader returns and every consumer relies on.

3D volumes are held in ONE canonical orientation whatever the file format: RAS+, array axes in
x, y, z order, as nibabel's ``as_closest_canonical`` gives.  ``data[i, j, k]`` is the voxel at
index (i, j, k) and ``affine @ [i, j, k, 1]`` is its position in RAS millimetres; increasing i
moves towards the patient's Right, j towards Anterior, k towards Superior (the affine's rotation
part is diagonal-dominant with positive diagonal).  DICOM's LPS is converted on load.

2D images (for the segmentation backend's 2D mode) keep image convention: ``data`` is
(rows, cols) for grey or (rows, cols, channels) for colour, ``spacing`` has two entries and
``affine`` is a 3D affine that maps (col, row) onto a plane (identity scaled by spacing).
"""

from __future__ import annotations

import mmap
import sys
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Volume:
    """A scalar 3D volume (or a 2D image) in canonical orientation.

    Attributes
    ----------
    data : ndarray
        3D: shape (X, Y, Z), RAS+ axis order.  2D: (rows, cols) or (rows, cols, channels).
        Values are in physical units where known (CT: Hounsfield units after rescale).
    spacing : tuple of float
        Millimetres per array axis (3 entries for 3D, 2 for 2D).
    affine : ndarray, shape (4, 4)
        Voxel index (i, j, k, 1) → RAS millimetres.
    source_orientation : str
        Orientation code of the file as stored, e.g. ``"LPS"`` or ``"RAS"`` ("" for 2D images).
    path : str or None
        Where it was loaded from (None for generated data).
    metadata : dict
        Whatever the format told us: ``modality``, ``units`` ("HU"), ``rescale_slope``,
        ``rescale_intercept``, ``series_uid``, ``warnings`` (list of str), ...
    """

    data: np.ndarray
    spacing: tuple[float, ...]
    affine: np.ndarray
    source_orientation: str = "RAS"
    path: str | None = None
    metadata: dict = field(default_factory=dict)

    @property
    def is_2d(self) -> bool:
        """True for a 2D image (grey or colour)."""
        return len(self.spacing) == 2

    @property
    def spatial_shape(self) -> tuple[int, ...]:
        """Shape without the channel axis."""
        return tuple(self.data.shape[: len(self.spacing)])

    @property
    def channel_axis(self) -> int | None:
        """-1 for a colour 2D image, else None."""
        return -1 if self.data.ndim > len(self.spacing) else None

    def value_range(self) -> tuple[float, float]:
        """(min, max) of the data as Python floats.

        Computed once per data array (a full read of a big memory-mapped volume costs seconds);
        assigning a new ``data`` array recomputes it.  Code that edits ``data`` in place must
        call :meth:`forget_value_range`.
        """
        cached = self.__dict__.get("_value_range")
        if cached is not None and cached[0] is self.data:
            return cached[1]
        rng = data_range(self.data)
        self.__dict__["_value_range"] = (self.data, rng)
        return rng

    def forget_value_range(self) -> None:
        """Drop the cached :meth:`value_range` (after editing ``data`` in place)."""
        self.__dict__.pop("_value_range", None)


def sample_voxels(data: np.ndarray, n: int) -> np.ndarray:
    """About ``n`` voxels of ``data`` on a regular grid, as a flat array, without copying the
    volume: every axis is strided (a view), only the sample is copied.  ``data.ravel()[::k]``
    copies a whole memory-mapped or reoriented (non-C-ordered) volume first.

    >>> sample_voxels(np.arange(1000).reshape(10, 10, 10), 125).size
    125
    """
    step = max(1, int(round((data.size / max(int(n), 1)) ** (1.0 / max(data.ndim, 1)))))
    return np.asarray(data[(slice(None, None, step),) * data.ndim]).ravel()


def data_range(data: np.ndarray, *, chunk_voxels: int = 1 << 24) -> tuple[float, float]:
    """(min, max) of ``data`` in one pass over it, in chunks along the slowest memory axis.

    Chunking keeps a memory-mapped file's pages from all staying resident: each chunk's pages
    are released after it is read (:func:`release_pages`).
    """
    arr = np.asarray(data)
    if arr.size == 0:
        raise ValueError("empty data has no value range")
    if arr.ndim != 3 or file_mapping(arr) is None:
        return float(np.min(arr)), float(np.max(arr))
    from tagcast.model.layout import dense_view

    view = dense_view(arr)   # slabs along the slowest memory axis, also of a flipped file map
    step = max(1, chunk_voxels // max(1, int(np.prod(view.shape[1:]))))
    lo, hi = np.inf, -np.inf
    for a in range(0, view.shape[0], step):
        block = view[a:a + step]
        lo, hi = min(lo, float(block.min())), max(hi, float(block.max()))
        release_pages(arr)
    return lo, hi


#: <linux/mman.h> MADV_PAGEOUT (Linux ≥ 5.4); CPython's mmap module does not always export it
_LINUX_MADV_PAGEOUT = 21


def file_mapping(arr) -> mmap.mmap | None:
    """The ``mmap`` a (view of a) memory-mapped array reads from, or None for in-memory data."""
    base = arr
    while base is not None:
        if isinstance(base, mmap.mmap):
            return base
        if isinstance(base, np.memmap) and getattr(base, "_mmap", None) is not None:
            return base._mmap
        base = getattr(base, "base", None)
    return None


def release_pages(arr, part=None) -> None:
    """Let the OS drop the resident pages of a memory-mapped array (no-op for in-memory data).

    Pages of a file map that were read count towards the process's RSS until released.  A
    read-only map, or a copy-on-write map nothing was written to, gets MADV_DONTNEED: the pages
    leave the process but stay in the page cache, so a later read is cheap.  A copy-on-write
    map holding edits gets MADV_PAGEOUT (Linux ≥ 5.4), which keeps the edited pages (DONTNEED
    would throw them away) but also drops clean pages from the page cache.  Elsewhere: nothing.

    ``part``: the slab of ``arr`` just read (a view of the same map) — only the pages it spans
    are advised and searched for edits.  A slab-by-slab pass that released the whole map after
    every slab read the whole map's ``/proc/self/pagemap`` each time: quadratic in the volume
    (0.54 s of a 1 GB render).  Without ``part``, the pages ``arr`` spans.
    """
    m = file_mapping(arr)
    if m is None or not hasattr(m, "madvise") or not sys.platform.startswith("linux"):
        return
    span = _page_span(m, arr if part is None else part)
    if span is None:
        return
    start, length = span
    try:
        # only a copy-on-write map can hold private (edited) pages: a read-only one (a pyramid
        # cache level) skips the /proc/self/pagemap scan
        if _map_mode(arr) in ("r", "r+") or not _has_private_pages(m, start, length):
            m.madvise(mmap.MADV_DONTNEED, start, length)
        else:
            m.madvise(getattr(mmap, "MADV_PAGEOUT", _LINUX_MADV_PAGEOUT), start, length)
    except (OSError, ValueError):
        pass


def _map_address(m: mmap.mmap) -> int | None:
    try:
        return np.frombuffer(m, np.uint8).ctypes.data
    except (TypeError, ValueError):
        return None


def _page_span(m: mmap.mmap, view) -> tuple[int, int] | None:
    """(page-aligned start, length) in map ``m`` of the bytes ``view`` spans (any strides, also
    negative); the whole map when ``view`` does not lie in it; None when it is empty."""
    if len(m) == 0:
        return None
    view = np.asarray(view)
    if view.size == 0:
        return None
    addr = _map_address(m)
    lo = hi = view.__array_interface__["data"][0]
    for n, stride in zip(view.shape, view.strides):
        if stride < 0:
            lo += (n - 1) * stride
        else:
            hi += (n - 1) * stride
    hi += view.itemsize
    if addr is None or lo < addr or hi > addr + len(m):
        return 0, len(m)
    start = (lo - addr) // mmap.PAGESIZE * mmap.PAGESIZE
    return start, hi - addr - start


def _map_mode(arr) -> str | None:
    """The ``np.memmap`` mode ("r", "r+", "c", …) behind a (view of a) mapped array, or None."""
    base = arr
    while base is not None:
        if isinstance(base, np.memmap) and getattr(base, "_mmap", None) is not None:
            return str(base.mode)
        base = getattr(base, "base", None)
    return None


def _has_private_pages(m: mmap.mmap, start: int = 0, length: int | None = None) -> bool:
    """True when some page of map ``m`` (of its bytes ``start`` … ``start + length``) is private
    (written copy-on-write) — or when unsure.

    Reads the map's entries in ``/proc/self/pagemap``: bit 63 = present, bit 61 = file-backed
    page; a present page without bit 61 is an anonymous copy made by a write.
    """
    length = len(m) - start if length is None else length
    if len(m) == 0 or length <= 0:
        return False
    addr = _map_address(m)
    if addr is None:
        return True
    addr += start
    page = mmap.PAGESIZE
    first, n = addr // page, -(-(addr % page + length) // page)
    try:
        with open("/proc/self/pagemap", "rb") as fh:
            fh.seek(first * 8)
            entries = np.frombuffer(fh.read(n * 8), np.uint64)
    except OSError:
        return True
    if len(entries) != n:
        return True
    present = (entries >> np.uint64(63)) & np.uint64(1)
    file_page = (entries >> np.uint64(61)) & np.uint64(1)
    return bool(np.any((present == 1) & (file_page == 0)))
