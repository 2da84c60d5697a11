"""``load_volume`` / ``load_labels``: pick the reader, validate, put the data in RAS+.

Format is decided by the name (``.nii``, ``.nii.gz``, ``.nrrd``, ``.nhdr``, ``.dcm``, ``.tif``,
``.npy``, ``.npz``, ``.png``, ``.jpg`` …; a folder is a DICOM series) and, for other names, by the
file's first bytes.  Every failure is a one-line :class:`TagcastError` naming the file.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from tagcast.errors import TagcastError
from tagcast.model.labels import LabelVolume, labels_from_array
from tagcast.model.volume import Volume
from tagcast.io.source_grid import grid_of_raw
from tagcast.io.geometry import format_affine, grids_match, orientation_code, spacing_from_affine, to_canonical
from tagcast.io.validation import RawImage, check_affine, check_finite, check_path, quiet_libraries, squeeze_to_spatial
from tagcast.wording import count, noun

SUPPORTED = ("NIfTI (.nii, .nii.gz), OME-Zarr and zarr folders, NRRD (.nrrd, .nhdr), 3D Slicer segmentations (.seg.nrrd), "
             "MetaImage (.mha, .mhd), DICOM (a series folder or a .dcm file), a folder of "
             "per-structure NIfTI masks (labels), TIFF (.tif, .tiff), NumPy (.npy, .npz), PNG/JPEG/BMP")
_SUFFIX_FORMAT = {".nii": "nifti", ".nii.gz": "nifti", ".nrrd": "nrrd", ".nhdr": "nrrd",
                  ".seg.nrrd": "seg-nrrd", ".mha": "metaimage", ".mhd": "metaimage",
                  ".dcm": "dicom", ".dicom": "dicom", ".ima": "dicom", ".tif": "tiff",
                  ".tiff": "tiff", ".npy": "numpy", ".npz": "numpy", ".png": "image",
                  ".jpg": "image", ".jpeg": "image", ".bmp": "image"}


def detect_format(path: Path) -> str:
    """One of "dicom-folder", "mask-folder", "dicom", "nifti", "nrrd", "seg-nrrd", "metaimage",
    "tiff", "numpy", "image"."""
    if path.is_dir():
        from tagcast.io.mask_folder import is_mask_folder
        from tagcast.io.zarr_io import is_zarr_folder

        if is_zarr_folder(path):
            return "zarr"

        return "mask-folder" if is_mask_folder(path) else "dicom-folder"
    name = path.name.lower()
    for suffix in sorted(_SUFFIX_FORMAT, key=len, reverse=True):
        if name.endswith(suffix):
            return _SUFFIX_FORMAT[suffix]
    with open(path, "rb") as fh:
        head = fh.read(352)
    if len(head) >= 132 and head[128:132] == b"DICM":
        return "dicom"
    if head.startswith(b"NRRD000"):
        return "seg-nrrd" if b"\nSegment0_" in _nrrd_header_bytes(path) else "nrrd"
    if len(head) >= 348 and head[344:348] in (b"n+1\0", b"ni1\0", b"n+2\0"):
        return "nifti"
    if head.startswith(b"\x93NUMPY") or head.startswith(b"PK\x03\x04"):
        return "numpy"
    if head[:4] in (b"II*\0", b"MM\0*", b"II+\0", b"MM\0+"):
        return "tiff"
    if head.startswith(b"\x89PNG") or head.startswith(b"\xff\xd8\xff") or head.startswith(b"BM"):
        return "image"
    if name.endswith(".tagcast.json"):
        raise TagcastError(_scene_given(path), path=path)
    raise TagcastError(f"unrecognised file type; tagcast reads {SUPPORTED}", path=path)


def _scene_given(path: Path) -> str:
    """The refusal of a viewer scene given where an image or label file goes: which files it names
    (a user who saved a scene tries ``tagcast info`` / ``stats`` on it — walk-session11.md)."""
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
        image, seg = str(manifest["image"]), str(manifest["segmentation"])
    except (OSError, ValueError, KeyError, TypeError):
        image, seg = "its image", path.name[: -len(".tagcast.json")] + ".seg.nrrd"
    return (f"a scene saved by the viewer, not an image or label file: open it with "
            f"'tagcast view {path.name}', or give the files it names (the image {image}, "
            f"the segmentation {seg})")


def read_raw(path, *, series_uid: str | None = None, level: int = 0) -> RawImage:
    """Read any supported file into a :class:`RawImage` (file axis order, RAS affine).

    ``level`` picks a resolution level of a multiscale OME-Zarr image (0 = full resolution)."""
    with quiet_libraries():
        return _read_raw(path, series_uid, level)


def _read_raw(path, series_uid: str | None, level: int = 0) -> RawImage:
    p = check_path(path)
    fmt = detect_format(p)
    if level and fmt != "zarr":
        raise TagcastError(f"resolution level {level} asked for, but only OME-Zarr images have "
                           "levels", path=p)
    if series_uid is not None and fmt not in ("dicom-folder", "dicom"):
        raise TagcastError(f"a SeriesInstanceUID ({series_uid}) names a series of a DICOM folder, "
                           "but this is not one; leave --series-uid out for it", path=p)
    if fmt == "zarr":
        from tagcast.io.zarr_io import read as read_zarr
        return read_zarr(p, level=level)
    if fmt == "dicom-folder":
        from tagcast.io.dicom import read_folder
        return read_folder(p, series_uid=series_uid)
    if fmt == "dicom":
        from tagcast.io.dicom import read_file
        raw = read_file(p)
        if series_uid is not None and raw.metadata.get("series_uid") != series_uid:
            raise TagcastError(f"this file belongs to series {raw.metadata.get('series_uid')}, "
                               f"not {series_uid}", path=p)
        return raw
    if fmt == "mask-folder":
        from tagcast.io.mask_folder import read
    elif fmt == "nifti":
        from tagcast.io.nifti import read
    elif fmt == "nrrd":
        from tagcast.io.nrrd_io import read
    elif fmt == "seg-nrrd":
        from tagcast.io.seg_nrrd import read
    elif fmt == "metaimage":
        from tagcast.io.metaimage import read
    elif fmt == "tiff":
        from tagcast.io.tiff import read
    elif fmt == "numpy":
        from tagcast.io.numpy_io import read
    else:
        from tagcast.io.image2d import read
    return read(p)


def load_volume(path, *, series_uid: str | None = None, level: int = 0) -> Volume:
    """Load a 3D volume (RAS+, x-y-z axes) or a 2D image from any supported format.

    A DICOM folder with several series needs ``series_uid`` (or a choice kept by
    :func:`tagcast.io.dicom_series.choosing`); without one it is refused listing them
    (:class:`~tagcast.io.dicom_series.SeveralSeries`).

    Integer data keeps its dtype (after any DICOM/NIfTI rescale that stays integral); float data
    becomes float32.  ``metadata["warnings"]`` lists what the caller should tell the user
    (assumed geometry, uneven slices, the series chosen…); the library prints nothing.

    >>> vol = load_volume("ct.nii.gz")          # doctest: +SKIP
    >>> vol.data.shape, vol.spacing, vol.source_orientation  # doctest: +SKIP
    ((512, 512, 120), (0.7, 0.7, 2.5), 'LPS')
    """
    from tagcast.io.dicom_series import chosen

    raw = read_raw(path, series_uid=series_uid or chosen(path, "image"), level=level)
    p = Path(path)
    data = raw.data
    if raw.is_2d:
        check_finite(data, p)
        meta = dict(raw.metadata, warnings=list(raw.warnings))
        return Volume(data=data, spacing=tuple(float(s) for s in raw.spacing_2d), affine=raw.affine,
                      source_orientation="", path=str(p), metadata=meta)
    data = squeeze_to_spatial(np.asarray(data), p)
    if data.dtype == bool:
        data = data.astype(np.uint8)
    elif data.dtype.kind == "f" and data.dtype != np.float32:
        check_finite(data, p)
        with np.errstate(over="ignore"):  # values beyond float32 become inf: said as such
            wide, data = data, data.astype(np.float32)
        try:
            check_finite(data, p)         # slab by slab, as below
        except TagcastError:              # (was "the data contains an infinite value")
            raise TagcastError(f"the values reach {float(np.abs(wide).max()):.3g}, beyond the "
                               "float32 range tagcast works in (±3.4e38); rescale the data "
                               "(e.g. divide it by a power of ten) and save again",
                               path=p) from None
        del wide
    elif data.dtype.kind not in "iuf":
        raise TagcastError(f"voxel type {data.dtype} is not supported (need integers or floats)", path=p)
    check_finite(data, p)
    check_affine(raw.affine, p)
    source = raw.source_orientation or orientation_code(raw.affine)
    data, affine = to_canonical(data, raw.affine)
    meta = dict(raw.metadata, warnings=list(raw.warnings))
    meta.pop("seed_layer", None)      # a .seg.nrrd read as a volume: its seeds are not voxels
    meta["source_grid"] = grid_of_raw(raw, data.shape, affine)   # label outputs go back onto it
    return Volume(data=data, spacing=spacing_from_affine(affine), affine=affine,
                  source_orientation=source, path=str(p), metadata=meta)


def load_labels(path, *, like: Volume | None = None, level: int = 0) -> LabelVolume:
    """Load integer labels on the grid of ``like`` (shape and affine must agree).

    Any integer dtype (and floats with integral values) is accepted and mapped to compact IDs by
    :func:`tagcast.model.labels.labels_from_array`; ``metadata["source_dtype"]`` keeps the file's dtype.
    """
    from tagcast.io.dicom_series import SeveralSeries, chosen

    raw = _read_dicom_seg(path, like, level)
    try:
        if raw is None:
            raw = read_raw(path, series_uid=chosen(path, "labels"), level=level)
    except SeveralSeries as err:     # named with the labels' own option
        raise err.for_role("labels") from None
    p = Path(path)
    data = np.asarray(raw.data)
    source_dtype = str(raw.metadata.get("source_dtype", data.dtype))
    if raw.is_2d:
        if data.ndim != 2:
            raise TagcastError("labels must be a grey (one-channel) image, not colour", path=p)
        if np.dtype(source_dtype).kind in "iu" and data.dtype.kind == "f":
            data = data.astype(source_dtype)  # to_2d_image widened 16-bit ints to float32
        affine, spacing = raw.affine, raw.spacing_2d
    else:
        data = squeeze_to_spatial(data, p)
    check_finite(data, p)
    if data.dtype.kind == "f":
        if not np.all(data == np.round(data)):
            raise TagcastError(f"labels must be integers, but this {data.dtype} file has fractional "
                               "values; is it an intensity volume rather than labels?", path=p)
        if data.size and np.abs(data).max() > 2.0 ** 53:
            raise TagcastError("label values beyond ±2^53 cannot be exact in a float file; store "
                               "labels as integers", path=p)
    if not raw.is_2d:
        check_affine(raw.affine, p)
        data, affine = to_canonical(data, raw.affine)
        spacing = spacing_from_affine(affine)
        source_grid = grid_of_raw(raw, data.shape, affine)
    as_read = data
    if like is not None:
        if "reference_extent_offset" in raw.metadata and not raw.is_2d:
            data, affine = _place_on_grid(p, data, affine, like, raw.warnings)
        _check_same_grid(p, data.shape, affine, like)
    meta = dict(raw.metadata, warnings=list(raw.warnings))
    seed_layer = meta.pop("seed_layer", None)   # a .seg.nrrd's seeds, from the same read
    if "label_names" not in meta:   # a NIfTI label table (TotalSegmentator's names; header only)
        from tagcast.io.nifti_labels import label_names

        names = label_names(p)
        if names:
            meta["label_names"] = names
    if not raw.is_2d:   # written back on the stored grid: the volume's when placed on it
        placed = like is not None and (data is not as_read or meta.get("format") == "DICOM SEG")
        meta["source_grid"] = (like.metadata.get("source_grid") if placed else None) or source_grid
    meta.pop("source_dtype", None)
    if data.dtype.kind not in "iu":
        meta["file_dtype"] = source_dtype
    # the file's value histogram, kept per file: a big label file that is already compact is then
    # not read at all here (placed on another grid, the values may differ: counted afresh)
    histogram = _label_histogram(p, data) if data is as_read else None
    try:
        # a .seg.nrrd's voxels are decoded into an array of their own (no file map, no cache):
        # compact already, they are the IDs — no second copy of the label map (SEGOPEN)
        owned = raw.metadata.get("format") == "Slicer segmentation"
        labels = labels_from_array(data, affine=affine, spacing=spacing, path=str(p), metadata=meta,
                                   histogram=histogram, owned=owned)
    except TagcastError as err:
        raise TagcastError(str(err), path=p) from err
    if "empty_values" in meta:       # a .seg.nrrd's empty segments stay objects
        from tagcast.io.seg_nrrd import with_empty_segments

        labels = with_empty_segments(labels)
    if histogram is not None and int(labels.values.max()) < len(histogram):
        # the voxels per compact ID are the histogram at the values: the scene open's label
        # priority takes them instead of a second pass over the map (~1 s for a 1 GB CT)
        from tagcast.model.labels import remember_read_counts

        remember_read_counts(labels, histogram[labels.values])
    if like is not None and level == 0 and not raw.is_2d:
        from tagcast.io.seg_nrrd import is_seg_nrrd_name, read_seeds

        if is_seg_nrrd_name(p):      # grow seeds saved with the segmentation (header only if none)
            found = (seed_layer, raw.affine) if seed_layer is not None else read_seeds(p)
            if found is not None:
                seeds, seed_affine = to_canonical(*found)
                seeds, seed_affine = _place_on_grid(p, seeds, seed_affine, like, [])
                _check_same_grid(p, seeds.shape, seed_affine, like)
                labels.metadata["seeds"] = _contiguous_seeds(seeds)
    return labels


def _read_dicom_seg(path, like, level: int):
    """A DICOM SEG file read as labels — on ``like``'s grid when given (placed by the frames'
    physical positions: :mod:`tagcast.io.dicom_seg`) — or None for any other file."""
    p = check_path(path)
    if p.is_dir() or detect_format(p) != "dicom":
        return None
    from tagcast.io.dicom_seg import is_dicom_seg, read

    if not is_dicom_seg(p):
        return None
    if level:
        raise TagcastError(f"a DICOM SEG has no resolution levels (level {level} asked for)", path=p)
    with quiet_libraries():
        return read(p, like=like if like is not None and not like.is_2d else None)


def _contiguous_seeds(seeds: np.ndarray) -> np.ndarray:
    """A seed layer in C order, copied (when flipped to RAS) only where seeds are: a whole copy
    would write every page of a nearly all-zero int64 layer (4 GB for a 1 GB CT)."""
    if seeds.flags.c_contiguous:
        return seeds
    out = np.zeros(seeds.shape, seeds.dtype)
    where = np.nonzero(seeds)
    out[where] = seeds[where]
    return out


def _label_histogram(path: Path, data: np.ndarray):
    """The value histogram of uint8/uint16 labels read from file ``path``: from the pyramid
    cache (:mod:`tagcast.io.pyramid_cache`, keyed by the file) when there, else counted and
    stored there.  None for other dtypes (compaction counts them its own way)."""
    if data.dtype not in (np.uint8, np.uint16) or not data.size:
        return None
    from tagcast.io.pyramid_cache import default_cache
    from tagcast.model.labels import label_histogram

    cache = default_cache()
    key = None if cache is None else cache.key(path, kind="label-histogram", dtype=str(data.dtype),
                                                 shape=list(data.shape))
    size = 1 << (8 * data.dtype.itemsize)
    if key is not None:
        got = cache.load_arrays(key, 0, "histogram")
        hits = None if got is None else got.get("hits")
        # an entry is used only when it is exactly what was stored: the right length and total,
        # non-negative, and its digest matches (an edited or damaged entry would drop labels)
        if hits is not None and hits.shape == (size,) and hits.dtype.kind in "iu" \
                and int(hits.min()) >= 0 and int(hits.sum()) == data.size \
                and got.get("digest") is not None \
                and bytes(np.asarray(got["digest"], np.uint8)) == _digest(hits):
            return hits.astype(np.int64)
    hits = label_histogram(data)
    if key is not None:
        cache.store_arrays(key, 0, "histogram", {"hits": hits, "digest": np.frombuffer(
            _digest(hits), np.uint8)})
    return hits


def _digest(hits: np.ndarray) -> bytes:
    import hashlib

    return hashlib.sha256(np.ascontiguousarray(hits, np.int64).tobytes()).digest()


def _check_same_grid(path: Path, shape, affine, like: Volume) -> None:
    like_shape = like.spatial_shape
    ok = tuple(shape) == tuple(like_shape) if like.is_2d else \
        grids_match(shape, affine, like_shape, like.affine)
    if not ok:
        ref = like.path or "the volume"
        # say what differs (an affine shown twice, the same, hid a shape mismatch in noise)
        same_shape = tuple(shape) == tuple(like_shape)
        same_affine = np.shape(affine) == np.shape(like.affine) and np.allclose(
            np.asarray(affine, float), np.asarray(like.affine, float))
        parts = [] if same_shape else [f"labels shape {_fmt(shape)} vs volume shape {_fmt(like_shape)}"]
        if not like.is_2d and (same_shape or not same_affine):
            parts.append(f"labels affine {format_affine(affine)} vs volume affine "
                         f"{format_affine(like.affine)}")
        elif not like.is_2d:
            parts[-1] += " (the same affine)"
        raise TagcastError(
            f"labels grid does not match {ref}: {'; '.join(parts)}; give the volume these labels "
            "were made on, or resample them onto its grid", path=path)


def _place_on_grid(path: Path, data: np.ndarray, affine, like: Volume, warnings: list):
    """Put a segmentation saved on a shifted sub- or super-grid into ``like``'s grid.

    Slicer saves a segmentation cropped to its segments, or on the union of the segments and
    the volume when a segment reaches outside it.  When the axes agree and the file's first
    voxel sits on a voxel of the volume, the labels are copied into place, never resampled;
    labelled voxels outside the volume are left out (and counted in a warning).  Anything else
    goes to the grid check.
    """
    like_shape = np.array(like.spatial_shape)
    if like.is_2d or grids_match(data.shape, affine, tuple(like_shape), like.affine):
        return data, affine
    ref = np.asarray(like.affine, float)
    offset = np.linalg.solve(ref[:3, :3], np.asarray(affine, float)[:3, 3] - ref[:3, 3])
    start = np.round(offset).astype(int)
    spacing = min(spacing_from_affine(ref))
    if (np.abs(offset - start).max() > 0.01
            or np.abs(np.asarray(affine)[:3, :3] - ref[:3, :3]).max() > max(1e-3, 0.01 * spacing)):
        return data, affine
    lo = np.maximum(start, 0)
    hi = np.minimum(start + np.array(data.shape), like_shape)
    if np.any(hi <= lo):
        return data, affine  # no voxel in common: the grid check says so
    inside = data[tuple(slice(a - s, b - s) for a, b, s in zip(lo, hi, start))]
    full = np.zeros(tuple(like_shape), data.dtype)
    full[tuple(slice(a, b) for a, b in zip(lo, hi))] = inside
    if np.any(start > 0) or np.any(start + np.array(data.shape) < like_shape):
        warnings.append(f"the segmentation covers voxels {tuple(lo.tolist())}..{tuple((hi - 1).tolist())} "
                        f"of the volume's {_fmt(like_shape)} grid (saved cropped); placed there, "
                        "background elsewhere")
    left_out = int(np.count_nonzero(data)) - int(np.count_nonzero(inside))
    if left_out:
        warnings.append(f"{count(left_out, 'labelled voxel')} {noun(left_out, 'lies', 'lie')} "
                        "outside the volume (the segmentation's grid reaches beyond it) and "
                        f"{noun(left_out, 'is', 'are')} left out")
    return full, ref.copy()


def _nrrd_header_bytes(path: Path, limit: int = 1 << 20) -> bytes:
    """The text header of an NRRD file (up to the blank line), at most ``limit`` bytes."""
    with open(path, "rb") as fh:
        head = fh.read(limit)
    return head.split(b"\n\n", 1)[0]


def _fmt(shape) -> str:
    return "×".join(str(int(s)) for s in shape)
