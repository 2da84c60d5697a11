"""NIfTI-1/2 (.nii, .nii.gz) via nibabel: read with the header's affine, write canonically."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tagcast.errors import TagcastError
from tagcast.io.validation import RawImage, check_claimed_size, wrap_read_errors

_UNIT_TO_MM = {"mm": 1.0, "unknown": 1.0, "micron": 1e-3, "meter": 1e3}


def is_nifti_name(path) -> bool:
    """True for ``.nii`` and ``.nii.gz`` file names."""
    name = Path(path).name.lower()
    return name.endswith(".nii") or name.endswith(".nii.gz")


def read(path: Path) -> RawImage:
    """Read a NIfTI file: data as stored (scaled by scl_slope/inter when set), affine RAS mm.

    An uncompressed ``.nii`` whose values need no scaling is memory-mapped copy-on-write
    (``mmap="c"``): nothing is read until a consumer touches the voxels, edits stay in memory,
    the file is never written.  Compressed files and scaled data are read into memory.
    """
    import nibabel as nib

    from tagcast.progress import current_hook

    compressed = _is_gzip(path)
    hook = current_hook() if compressed else None
    stream = None
    with wrap_read_errors(path, "NIfTI"):
        if hook is not None:   # decompressed once, through a reader that reports progress
            stream, img = _open_gzip_with_progress(path, hook)
        else:
            img = nib.load(str(path), mmap=False if compressed else "c")
        if not isinstance(img, (nib.Nifti1Image, nib.Nifti2Image)):
            raise TagcastError(f"nibabel read this as {type(img).__name__}, not NIfTI", path=path)
        header = img.header
        shape = tuple(int(s) for s in img.shape)
        dtype = img.get_data_dtype()
        nbytes = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
        size = path.stat().st_size
        offset = int(header.get_data_offset())
        check_claimed_size(path, nbytes, size if compressed else size - offset, compressed=compressed)
        try:
            data = np.asanyarray(img.dataobj)
            if stream is not None:
                stream[1].finish()
        finally:
            if stream is not None:   # the gzip stream, then the file under it
                stream[0].close()
                stream[1].close()
        affine = np.array(img.affine, dtype=float)
        space_unit = header.get_xyzt_units()[0]
        qcode, scode = int(header["qform_code"]), int(header["sform_code"])
        stored = {"nifti_qform": header.get_qform(), "nifti_sform": header.get_sform(),
                  "nifti_qform_code": qcode, "nifti_sform_code": scode,
                  "nifti_xyz_unit": space_unit}   # so labels are written back on this grid

    warnings = []
    if qcode == 0 and scode == 0:
        warnings.append("the NIfTI header has no qform/sform orientation; nibabel's fallback "
                        "affine (voxel sizes only, LAS) was used")
    elif qcode > 0 and scode > 0:
        apart = _forms_apart(stored["nifti_qform"], stored["nifti_sform"], shape)
        if apart > 0.01:
            warnings.append(f"the NIfTI header's qform (code {qcode}) and sform (code {scode}) "
                            f"place the voxels up to {apart:.3g} mm apart; tagcast uses the sform, "
                            "as nibabel, FSL and SPM do, but ITK-based tools (3D Slicer, ITK-SNAP, "
                            "SimpleITK) may show this image where the qform puts it")
    scale = _UNIT_TO_MM.get(space_unit, 1.0)
    if scale != 1.0:
        affine[:3, :] *= scale
        warnings.append(f"spatial units were {space_unit}; converted to mm")
    if data.ndim == 2:  # a single slice stored as a 2D NIfTI: keep it a one-slice volume
        data = data[:, :, None]
    meta = {"format": "NIfTI", "source_dtype": str(dtype), **stored}
    descrip = bytes(header["descrip"]).split(b"\0")[0].decode("latin-1").strip()
    if descrip:
        meta["description"] = descrip
    return RawImage(data=data, affine=affine, metadata=meta, warnings=warnings)


def write(data: np.ndarray, affine: np.ndarray, tmp_path: Path, *, grid=None,
          description: str = "") -> None:
    """Write ``data`` with ``affine`` (RAS) as NIfTI-1; sform and qform both "scanner".

    ``grid`` (a :class:`~tagcast.io.source_grid.SourceGrid` read from a NIfTI): its stored
    qform/sform matrices, codes and unit are written instead, so the output's header matches
    the input's (``data``/``affine`` are then on that stored grid).  ``description`` goes into
    the header's 80-byte ``descrip`` field (a mask folder's masks keep their label value there)."""
    import nibabel as nib

    arr = np.asarray(data)
    img = nib.Nifti1Image(arr, np.asarray(affine, float), dtype=arr.dtype)
    head = grid.header if grid is not None else {}
    if "nifti_qform_code" in head and (head["nifti_qform_code"] or head["nifti_sform_code"]):
        img.header.set_xyzt_units(head.get("nifti_xyz_unit") or "mm")
        qcode, scode = head["nifti_qform_code"], head["nifti_sform_code"]
        img.set_sform(head["nifti_sform"], code=scode)
        img.set_qform(head["nifti_qform"], code=qcode)
    else:
        img.header.set_xyzt_units("mm")
        img.set_sform(img.affine, code=1)
        img.set_qform(img.affine, code=1)
    if description:
        img.header["descrip"] = description.encode("ascii")[:80]
    nib.save(img, str(tmp_path))


def _forms_apart(qform: np.ndarray, sform: np.ndarray, shape) -> float:
    """The largest distance (file units) between where the two affines put the grid's corner
    voxels: 0 when they agree."""
    n = [max(int(s) - 1, 0) for s in tuple(shape)[:3]] + [0] * (3 - len(tuple(shape)[:3]))
    corners = np.array([[i, j, k, 1.0] for i in (0, n[0]) for j in (0, n[1]) for k in (0, n[2])]).T
    return float(np.linalg.norm((np.asarray(qform) - np.asarray(sform)) @ corners, axis=0).max())


def _open_gzip_with_progress(path: Path, hook):
    """``((gzip file, progress reader), image)``: a .nii.gz opened by nibabel from a gzip stream
    over a :class:`~tagcast.progress.ProgressReader`, so reading the voxels reports how much
    of the compressed file is consumed."""
    import gzip

    import nibabel as nib

    from tagcast.progress import ProgressReader

    raw = ProgressReader(open(path, "rb"), path, hook)
    gz = gzip.GzipFile(fileobj=raw, mode="rb")
    try:
        head = gz.read(4)
        gz.seek(0)
        sizeof_hdr = {int.from_bytes(head, "little"), int.from_bytes(head, "big")}
        klass = nib.Nifti2Image if 540 in sizeof_hdr else nib.Nifti1Image
        return (gz, raw), klass.from_stream(gz)
    except BaseException:
        gz.close()
        raw.close()
        raise


def _is_gzip(path: Path) -> bool:
    with open(path, "rb") as fh:
        return fh.read(2) == b"\x1f\x8b"

