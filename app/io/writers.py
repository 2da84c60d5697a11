"""Atomic writers for labels and volumes: NIfTI, NRRD, Slicer ``.seg.nrrd``, MetaImage (3D), PNG (2D).

Nothing is ever half-written: the data goes to a hidden temporary file in the target folder,
which replaces the target with ``os.replace`` only once it is complete (same folder, so the
rename is atomic).  On failure the temporary file is removed and an existing target is untouched.
An existing target is only replaced with ``force=True`` (the CLI's ``--force``).
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

import numpy as np

from tagcast.atomic import atomic_write  # noqa: F401 - re-exported (app.io.writers.atomic_write)
from tagcast.errors import TagcastError
from tagcast.io.source_grid import SourceGrid, on_source_grid
from tagcast.model.labels import LabelVolume, smallest_int_dtype  # noqa: F401 - re-exported
from tagcast.model.volume import Volume

_SUFFIX_KIND = ((".nii.gz", "nifti"), (".nii", "nifti"), (".seg.nrrd", "seg-nrrd"), (".nrrd", "nrrd"),
                (".mha", "metaimage"), (".mhd", "metaimage"), (".png", "png"))


def write_kind(path) -> str:
    """"nifti", "nrrd", "seg-nrrd", "metaimage", "png" from the file name; "mask-folder" for a
    name ending in ``/`` or an existing folder (``Path("out/")`` drops the slash); TagcastError
    otherwise."""
    name = Path(path).name.lower()
    folder = str(path).endswith(("/", os.sep)) or Path(path).expanduser().is_dir()
    for suffix, kind in _SUFFIX_KIND:
        if name.endswith(suffix) and not folder:
            return kind
    if folder and not name.endswith(".zarr"):  # a zarr store is a folder too, but not of masks
        return "mask-folder"
    raise TagcastError("cannot tell the output format from the name; end it with .nii.gz, "
                       ".nii, .nrrd, .seg.nrrd, .mha or .mhd (or .png for 2D), or with / for a "
                       "folder of masks", path=path)


def check_labels_output(path, *, force: bool = False, what: str = "") -> tuple[str, Path]:
    """``(kind, expanded path)`` of a labels output, refused (TagcastError) before any work
    when it could not be written: an unknown format, a missing or read-only folder, an existing
    file without ``force``; for a mask folder (a name ending in ``/`` or an existing folder)
    also one that holds other files (:func:`tagcast.atomic.check_writable_folder`).  Pass
    the original name (with its ``/``) to :func:`write_labels` afterwards.

    Unlike :func:`write_kind`, a command line names a mask folder only with the ``/``: an
    existing folder given without it is more likely a mistyped file name than a request to
    fill it with masks, so it is refused with a line saying how to ask for that."""
    from tagcast.atomic import check_writable, check_writable_folder

    kind = write_kind(path)
    if kind == "mask-folder":
        if not str(path).endswith(("/", os.sep)):
            raise TagcastError("is a folder; give a file name for the labels, or end the name "
                               "with / to write one NIfTI mask per object into it", path=path)
        return kind, check_writable_folder(path, force=force, what=what)
    target = check_writable(path, force=force, what=what)
    if kind == "metaimage" and target.name.lower().endswith(".mhd"):   # its voxels go beside it
        check_writable(target.with_suffix(".zraw"), force=force,
                       what=f"the voxel file of {target.name}")
    return kind, target


def write_labels(labels: LabelVolume, path, *, force: bool = False, lut=None,
                 like: Volume | None = None, mask_numbering: str = "file", seeds=None) -> Path:
    """Write labels in their FILE values (``labels.original()``), smallest fitting integer dtype.

    Labels that carry the grid they were read from (``metadata["source_grid"]``, set by
    ``load_volume``/``load_labels``; commands copy the input volume's) and still lie on it are
    written on that stored grid: the input's shape, array order, affine, NIfTI qform/sform
    codes or NRRD space — not tagcast's canonical RAS+ order.

    Parameters
    ----------
    labels : LabelVolume
    path : str or Path
        The format comes from the name: ``.nii``/``.nii.gz`` (NIfTI), ``.nrrd``, ``.seg.nrrd``
        (3D Slicer segmentation, one layer), ``.mha``/``.mhd`` (MetaImage), ``.png`` (2D labels,
        8 or 16 bit, non-negative values); a name ending in ``/`` or an existing folder gets
        one binary ``<name>.nii.gz`` mask per label (see :mod:`tagcast.io.mask_folder`).
    force : bool
        Replace an existing file (otherwise a TagcastError).
    lut : LookupTable, optional
        Names and colours written into a ``.seg.nrrd`` (``SegmentN_Name``/``_Color``); without
        it the labels' own (``labels.metadata["lut"]``, e.g. read from a ``.seg.nrrd`` or a mask
        folder) are used; a mask folder takes its file names from it.  Other formats carry no
        names and ignore it.
    like : Volume, optional
        The image the labels belong to: labels that carry no stored grid of their own (made in
        the viewer or by segmentation) are written on this image's stored grid.
    mask_numbering : {"file", "totalseg"}
        For a mask folder: keep the labels' values (each mask's header keeps its value; the
        folder reads back with them), or TotalSegmentator's class IDs (no values kept; every
        object must be named as a TotalSegmentator class).

    seeds : ndarray, optional
        The viewer's grow seeds on the labels' grid (0 none, a label value, -1 background): a
        ``.seg.nrrd`` keeps them as a second layer of seed segments
        (:func:`tagcast.io.seg_nrrd.read_seeds` reads them back); other formats leave them out.

    Returns
    -------
    Path
        The written file.
    """
    kind = write_kind(path)
    if like is not None and not isinstance(labels.metadata.get("source_grid"), SourceGrid) \
            and like.metadata.get("source_grid") is not None:
        labels = replace(labels, metadata=dict(labels.metadata,
                                               source_grid=like.metadata["source_grid"]))
    if kind == "mask-folder":
        from tagcast.io import mask_folder

        return mask_folder.write(labels, path, force=force, lut=lut, numbering=mask_numbering)
    values = np.asarray(labels.values, dtype=np.int64)
    dtype = smallest_int_dtype(int(values.min()), int(values.max()))
    # a compact map whose values are its IDs (0, 1, 2, …) is its own file values: no copy of it
    identity = labels.ids.dtype == dtype and np.array_equal(values, np.arange(len(values)))
    data = labels.ids if identity else values.astype(dtype)[labels.ids]
    # back on the input's own grid (array order, affine, header codes) when read from one
    data, affine, grid = on_source_grid(data, labels.affine, labels.metadata)
    if labels.ids.ndim == 2:
        if kind != "png":
            raise TagcastError("2D labels are written as PNG; use a .png name", path=path)
        if dtype not in (np.uint8, np.uint16):
            raise TagcastError(f"label values {values.min()}..{values.max()} do not fit a 16-bit "
                               "PNG (0..65535)", path=path)
        from tagcast.io.image2d import write_png
        return atomic_write(path, lambda tmp: write_png(data, tmp), force=force)
    if kind == "seg-nrrd":
        from tagcast.io import seg_nrrd

        _check_3d(data, path)
        table = lut if lut is not None else labels.metadata.get("lut")
        segments = labels.metadata.get("segments")
        empty = empty_objects(labels)
        if seeds is not None:     # the same way back to the stored grid as the labels
            seeds = on_source_grid(np.asarray(seeds), labels.affine, labels.metadata)[0]
        return atomic_write(path, lambda tmp: seg_nrrd.write(data, affine, tmp, lut=table,
                                                             segments=segments, empty_values=empty,
                                                             seeds=seeds),
                            force=force)
    return _write_3d(kind, data, affine, path, force, grid=grid)


def empty_objects(labels: LabelVolume) -> list[int]:
    """Values of the labels' table with no voxels: objects made but not painted yet (the
    editor's create, an empty segment read from Slicer).  The viewer's unused slots
    (``metadata["unused_values"]``: objects deleted or merged away) are not objects."""
    values = np.asarray(labels.values)
    if len(values) < 2:
        return []
    counts = labels.counts()
    counts = np.pad(counts, (0, max(len(values) - len(counts), 0)))
    unused = set(labels.metadata.get("unused_values", ()))
    return [int(v) for c, v in zip(counts[1:len(values)], values[1:])
            if c == 0 and int(v) not in unused]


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


def _check_3d(data: np.ndarray, path) -> None:
    if data.ndim != 3:
        raise TagcastError(f"expected 3D data, got shape {data.shape}", path=path)


def _write_3d(kind: str, data: np.ndarray, affine, path, force: bool, grid=None) -> Path:
    _check_3d(data, path)
    if kind == "png":
        raise TagcastError("PNG holds 2D images only; use .nii.gz or .nrrd for 3D", path=path)
    if kind in ("seg-nrrd", "mask-folder"):
        raise TagcastError("a .seg.nrrd or a mask folder holds labels; write a volume as .nrrd, "
                           ".nii.gz or .mha", path=path)
    if kind == "nifti":
        from tagcast.io.nifti import write
    elif kind == "metaimage":
        from tagcast.io import metaimage

        if Path(path).name.lower().endswith(".mhd"):
            return metaimage.write_detached(data, affine, path, force=force)
        write = metaimage.write
    else:
        from tagcast.io.nrrd_io import write
    header = grid.header if grid is not None else {}
    if (kind == "nifti" and "nifti_qform_code" in header) or (kind == "nrrd" and "nrrd_space" in header):
        # the input's own header: its qform/sform codes, its NRRD space
        return atomic_write(path, lambda tmp: write(data, affine, tmp, grid=grid), force=force)
    return atomic_write(path, lambda tmp: write(data, affine, tmp), force=force)
