"""Volumes as dask arrays for the chunked segmentation, and its OME-Zarr label output.

:func:`open_chunked` gives a dask array of a volume in tagcast's canonical RAS+ (x, y, z) order
whose blocks every worker reads itself: a zarr / OME-Zarr level through
:class:`~tagcast.io.zarr_io.LevelReader` (only the chunks a block touches); any other format
(NIfTI, NRRD, TIFF, NumPy, DICOM, …) is opened with :func:`tagcast.io.load_volume` — memory-
mapped where the format allows — and copied slab by slab into a scratch zarr store that the
workers read (a worker on another machine cannot map this machine's file); that copy is the
only one: the engine's filters read it as their raw store.

:func:`write_label_zarr` writes a label store as an OME-Zarr label image: a multiscale pyramid
(levels by :func:`tagcast.model.pyramid.downsample_labels`, the rarest-present rule, as
``tagcast convert`` makes them) with ``image-label`` colours and names, chunk by chunk.
"""

from __future__ import annotations

import warnings as _warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tagcast.errors import TagcastError


class _LevelBlocks:
    """Array-like over one level of a zarr image in (x, y, z) order; pickles as its path, so
    each worker opens the store itself."""

    def __init__(self, path, level: int, shape, dtype):
        self.path, self.level = str(path), int(level)
        self.shape, self.dtype, self.ndim = tuple(shape), np.dtype(dtype), 3
        self._reader = None

    def __getstate__(self):
        return {k: v for k, v in self.__dict__.items() if k != "_reader"}

    def __setstate__(self, state):
        self.__dict__.update(state, _reader=None)

    def __getitem__(self, index):
        from tagcast.io.zarr_io import LevelReader

        if self._reader is None:
            self._reader = LevelReader(self.path, level=self.level)
        index = tuple(index) + (slice(None),) * (3 - len(index))
        region = tuple(slice(*s.indices(n)[:2]) for s, n in zip(index, self.shape))
        return self._reader.read(region)


@dataclass
class ChunkedVolume:
    """A volume for the chunked engine: ``data`` (dask, x y z), its geometry and metadata."""

    data: object
    affine: np.ndarray
    spacing: tuple
    metadata: dict = field(default_factory=dict)
    staged: bool = False  # copied into a scratch store (not read in place)
    store: Path | None = None  # that store (``data`` reads it), for ``segment_chunked(staged=)``


def _canonical(arr, affine):
    """``geometry.to_canonical`` on a dask array: the same permutation and flips."""
    from nibabel import orientations as _ornt

    aff = np.asarray(affine, float)
    ornt = _ornt.io_orientation(aff)
    if np.array_equal(ornt, [[0, 1], [1, 1], [2, 1]]):
        return arr, aff
    for ax, flip in enumerate(ornt[:, 1]):
        if flip == -1:
            arr = arr[(slice(None),) * ax + (slice(None, None, -1),)]
    arr = arr.transpose(tuple(int(i) for i in np.argsort(ornt[:, 0])))
    return arr, aff @ _ornt.inv_ornt_aff(ornt, arr.shape)


def open_chunked(path, *, chunks: tuple, scratch: Path, progress=None) -> ChunkedVolume:
    """Open ``path`` as a :class:`ChunkedVolume` with blocks of ``chunks`` voxels.

    A zarr folder is read in place; other formats are staged into ``scratch/input.zarr``
    (``progress(fraction)`` while copying).  3D grey volumes only.
    """
    import dask.array as da

    from tagcast.io.load import detect_format
    from tagcast.io.validation import check_path

    p = check_path(path)
    if detect_format(p) == "zarr":
        from tagcast.io.geometry import spacing_from_affine
        from tagcast.io.zarr_io import LevelReader

        reader = LevelReader(p, level=0)
        blocks = _LevelBlocks(p, 0, reader.shape, reader.dtype)
        arr = da.from_array(blocks, chunks=chunks, asarray=True, lock=False,
                            name=f"tagcast-input-{abs(hash((str(p), chunks)))}")
        if reader.dtype.kind not in "iufb":
            raise TagcastError(f"voxel type {reader.dtype} is not supported", path=p)
        arr, affine = _canonical(arr, reader.affine)
        if any(len(set(c[:-1])) > 1 or c[-1] > c[0] for c in arr.chunks):
            arr = arr.rechunk(chunks)
        meta = {"format": "OME-Zarr", "warnings": list(reader.warnings)}
        return ChunkedVolume(data=arr, affine=affine, spacing=spacing_from_affine(affine),
                             metadata=meta)
    from tagcast.io import load_volume

    vol = load_volume(p)
    if vol.is_2d or vol.data.ndim != 3:
        raise TagcastError(f"the dask engine segments 3D grey volumes; this is "
                           f"{'a 2D image' if vol.is_2d else 'a colour volume'}: use "
                           "--engine memory", path=p)
    from tagcast.segmentation.chunked import from_zarr

    store = stage_array(vol.data, scratch / "input.zarr", chunks, progress=progress)
    data = from_zarr(store)
    return ChunkedVolume(data=data, affine=vol.affine, spacing=vol.spacing,
                         metadata=dict(vol.metadata), staged=True, store=store)


#: the staged store's attribute with the volume's (min, max), counted while copying (the
#: chunked engine's ``RANGE_ATTR``; the name is repeated so this module needs no dask)
RANGE_ATTR = "tagcast_value_range"


def stage_array(data, path: Path, chunks: tuple, *, progress=None) -> Path:
    """Copy an (x, y, z) array (memory-mapped or in memory) into a new zarr store, one slab of
    chunks at a time, releasing a mapped file's pages after each slab.  The store is the one
    copy the chunked engine makes of such an input (``segment_chunked(staged=)`` reads it as
    its raw store); the volume's (min, max), counted slab by slab, goes in its attribute
    :data:`RANGE_ATTR` (left out when not finite)."""
    import zarr

    from tagcast.model.volume import release_pages

    data = np.asarray(data) if not isinstance(data, np.ndarray) else data
    arr = zarr.create_array(store=str(path), shape=data.shape, chunks=chunks, dtype=data.dtype,
                            fill_value=0, compressors=None, overwrite=True)
    step = chunks[0]
    lo = hi = None
    for start in range(0, data.shape[0], step):
        sl = slice(start, min(start + step, data.shape[0]))
        slab = np.ascontiguousarray(data[sl])
        arr[sl] = slab
        if slab.size:
            lo = slab.min() if lo is None else np.minimum(lo, slab.min())  # NaN stays NaN
            hi = slab.max() if hi is None else np.maximum(hi, slab.max())
        release_pages(data)
        if progress is not None:
            progress(sl.stop / data.shape[0])
    if lo is not None and np.isfinite(lo) and np.isfinite(hi):
        arr.attrs[RANGE_ATTR] = [lo.item(), hi.item()]
    return Path(path)


def write_label_zarr(folder: Path, labels_path: str, *, affine, spacing, lut=None,
                     n_levels: int | None = None, progress=None) -> None:
    """Write the (x, y, z) label store at ``labels_path`` as an OME-Zarr label image into the new
    ``folder``: levels as ``tagcast convert`` writes labels (z, y, x axes in mm, per-level scale
    and translation, the RAS affine in ``attributes["tagcast"]``), ``image-label`` colours for
    every value present.  The pyramid is computed chunk by chunk on the active dask client."""
    import zarr
    from ome_zarr.writer import write_multiscale

    from tagcast.io.zarr_io import _image_label
    from tagcast.model.pyramid import downsample_labels, label_priority, level_affine
    from tagcast.segmentation.chunked._blocks import run_tasks

    src = zarr.open_array(store=str(labels_path), mode="r")
    chunks = tuple(int(c) for c in src.chunks)
    shape = tuple(int(n) for n in src.shape)
    from tagcast.segmentation.chunked import from_zarr

    xyz = from_zarr(labels_path)
    counts = _counts(xyz)
    values = np.flatnonzero(counts)
    if values.size == 0 or values[0] != 0:
        values = np.concatenate([[0], values])
    rank = label_priority(counts[: int(values.max()) + 1])
    if n_levels is None:
        n_levels = 1
        while max(shape) / 2 ** n_levels >= min(min(chunks), 64) and n_levels < 8:
            n_levels += 1
    aff0 = np.asarray(affine, float)
    zyx = xyz.transpose(2, 1, 0)
    levels = [zyx]
    for _ in range(1, n_levels):
        prev = levels[-1]
        even = prev.rechunk(tuple(max(2, c - c % 2) for c in chunks[::-1]))
        levels.append(even.map_blocks(lambda b: downsample_labels(b, rank), dtype=prev.dtype,
                                      chunks=tuple(tuple(-(-c // 2) for c in cs)
                                                   for cs in even.chunks)))
    transforms = []
    for lev in range(n_levels):
        a = level_affine(np.diag(list(np.asarray(spacing, float)) + [1.0]), lev)
        s, t = np.diag(a)[:3], a[:3, 3] + aff0[:3, 3]
        transforms.append([{"type": "scale", "scale": [float(v) for v in s[::-1]]},
                           {"type": "translation", "translation": [float(v) for v in t[::-1]]}])
    axes = [{"name": n, "type": "space", "unit": "millimeter"} for n in "zyx"]
    group = zarr.open_group(str(folder), mode="w-")
    ctx = progress() if progress is not None else _Null()
    with ctx, _warnings.catch_warnings():
        _warnings.simplefilter("ignore", DeprecationWarning)
        writes = write_multiscale(levels, group, axes=axes, coordinate_transformations=transforms,
                                  storage_options={"chunks": chunks[::-1]}, name="labels",
                                  compute=False)
        # through the engine's own waiting (not a plain dask.compute): a cluster whose every
        # worker died raises ClusterLost after tagcast.no-workers-timeout instead of waiting
        # for ever on tasks the scheduler keeps queued
        run_tasks(writes)
    attrs = dict(group.attrs)
    meta = _image_label(values, lut)
    meta.pop("source", None)  # a label image of its own, not under an image's labels/
    if isinstance(attrs.get("ome"), dict):
        ome = dict(attrs["ome"])
        ome["image-label"] = dict(meta, version=ome.get("version", "0.5"))
        group.attrs["ome"] = ome
    else:
        group.attrs["image-label"] = meta
    group.attrs["tagcast"] = {"affine": aff0.tolist(), "version": 1}


def _counts(xyz) -> np.ndarray:
    """Histogram of a uint8/uint16 dask label array (one reduction over the blocks, waited
    for as the segmentation's tasks are: ``run_tasks``)."""
    import dask

    from tagcast.segmentation.chunked._blocks import run_tasks

    n = 256 if xyz.dtype == np.uint8 else 65536
    parts = [dask.delayed(lambda b: np.bincount(np.asarray(b).ravel(), minlength=n))(blk)
             for blk in xyz.to_delayed().ravel()]
    return np.sum(run_tasks(parts), axis=0)


class _Null:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False
