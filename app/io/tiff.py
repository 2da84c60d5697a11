"""TIFF stacks (and 2D TIFF images) via tifffile.

A multi-page TIFF is a 3D stack in (page, row, column) order; it becomes (column, row, page) =
(x, y, z) with an axis-aligned affine — microscopy stacks carry no patient orientation, so RAS is
assumed.  Voxel size: OME-XML PhysicalSizeX/Y/Z when present; else x/y from the
XResolution/YResolution tags (inch or centimetre units, or ImageJ's ``unit``) and z from ImageJ's
``spacing``; without them 1 mm with a warning.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tagcast.errors import TagcastError
from tagcast.io.image2d import to_2d_image
from tagcast.io.validation import RawImage, wrap_read_errors

_UNIT_MM = {"mm": 1.0, "millimeter": 1.0, "cm": 10.0, "centimeter": 10.0, "m": 1000.0,
            "um": 1e-3, "\u00b5m": 1e-3, "\u03bcm": 1e-3, "\\u00b5m": 1e-3, "micron": 1e-3,
            "microns": 1e-3, "micrometer": 1e-3, "nm": 1e-6, "nanometer": 1e-6,
            "inch": 25.4, "in": 25.4}
_PAGE_AXES = "ZQITC"  # any single one of these beside Y and X is taken as the slice axis


def _read_series(path: Path, series) -> np.ndarray:
    """The series read into memory; a stack of whole pages page by page, reporting progress
    (and honouring Cancel) to the hook of :mod:`tagcast.progress` when one is set."""
    from tagcast.progress import current_hook

    hook = current_hook()
    pages = list(series.pages) if hook is not None else []
    shape = tuple(series.shape)
    if (hook is None or len(shape) < 3 or len(pages) != shape[0] or len(pages) < 2
            or any(p is None or tuple(p.shape) != shape[1:] for p in pages)):
        return series.asarray()
    out = np.empty(shape, series.dtype)
    total = len(pages)
    hook(str(path), 0, total)
    for i, page in enumerate(pages):
        out[i] = page.asarray()
        hook(str(path), i + 1, total)
    return out


def read(path: Path) -> RawImage:
    """Read a TIFF: 3D stacks → (x, y, z) volume; single pages → 2D image."""
    import tifffile

    with wrap_read_errors(path, "TIFF"):
        with tifffile.TiffFile(str(path)) as tf:
            if not tf.series:
                raise TagcastError("the TIFF holds no image series", path=path)
            series = tf.series[0]
            if np.dtype(series.dtype).kind not in "biuf":
                raise TagcastError(f"voxel type {series.dtype} is not supported (need integers "
                                   "or floats)", path=path)
            others = [tuple(s.shape) for s in tf.series[1:]]
            axes = series.axes
            mappable = series.dataoffset is not None and len(series.shape) >= 3
            data = None if mappable else _read_series(path, series)
            ij = tf.imagej_metadata or {}
            page = tf.pages[0]
            xy = _xy_spacing(page, ij)
            z = float(ij["spacing"]) if ij.get("spacing") is not None else None
            ome = _ome_spacing(tf.ome_metadata) if tf.is_ome else None
        if data is None:
            # an uncompressed stack stored contiguously: memory-mapped copy-on-write, read only
            # where it is used (the chunked path for big stacks; compressed ones are read whole)
            data = tifffile.memmap(str(path), series=0, mode="c")
    if data.ndim != len(axes) or data.size == 0:
        raise TagcastError(f"the TIFF's image data is unreadable (got shape {data.shape} for axes "
                           f"{axes!r}); the file is corrupt or truncated", path=path)
    keep = [i for i, s in enumerate(data.shape) if s != 1 or axes[i] in "YX"]
    data = data.reshape([data.shape[i] for i in keep])
    axes = "".join(axes[i] for i in keep)
    if axes == "SYX" and data.shape[0] in (3, 4):  # planar RGB(A) page
        data, axes = np.moveaxis(data, 0, -1), "YXS"
    if axes in ("YX", "YXS"):
        raw = to_2d_image(path, data)
        raw.warnings.extend(_series_warning(others, data.shape))
        if xy is not None:
            raw.spacing_2d = (xy[1], xy[0])
            raw.affine = np.diag([xy[0], xy[1], 1.0, 1.0])
        return raw
    if len(axes) == 4 and axes[1:] == "YXS" and data.shape[-1] in (3, 4):
        raise TagcastError(f"a colour ({'RGBA' if data.shape[-1] == 4 else 'RGB'}) stack of "
                           f"{data.shape[0]} pages of {data.shape[2]}×{data.shape[1]} pixels; tagcast "
                           "shows grey volumes: save one channel or a grey version as a Z stack "
                           "(Fiji: Image › Color › Split Channels, or Image › Type › 8-bit)", path=path)
    if len(axes) != 3 or axes[1:] != "YX" or axes[0] not in _PAGE_AXES:
        raise TagcastError(f"TIFF axes {axes!r} (shape {data.shape}) are not a grey 3D stack; "
                           "save one channel/time point as a single Z stack", path=path)
    warnings = _series_warning(others, data.shape)
    if axes[0] in "CT":
        warnings.append(f"the TIFF's {axes[0]} axis ({data.shape[0]} planes) was taken as slices")
    unit_scale = _UNIT_MM.get(str(ij.get("unit", "")).lower())
    if ome is not None and all(v is not None for v in ome):
        xy, z, unit_scale = ome[:2], ome[2], 1.0
    if xy is None:
        warnings.append("the TIFF stores no voxel size; assumed 1 mm voxels")
        sx = sy = sz = 1.0
    else:
        sx, sy = xy
        if z is not None and np.isfinite(z) and z > 0:
            sz = z * (unit_scale if unit_scale is not None else 1.0)
        else:
            sz = sx
            warnings.append(f"the TIFF stores no slice spacing; assumed {sz:g} mm "
                            "(equal to the pixel size)")
    volume = np.transpose(data, (2, 1, 0))  # a view: (page, row, col) → (x, y, z), Fortran order
    affine = np.diag([sx, sy, sz, 1.0])
    meta = {"format": "TIFF", "source_dtype": str(data.dtype)}
    if ij.get("unit"):
        meta["length_unit"] = str(ij.get("unit"))
    return RawImage(data=volume, affine=affine, source_orientation="RAS", metadata=meta,
                    warnings=warnings)


def _series_warning(others: list, shape) -> list[str]:
    """A warning when the TIFF holds more image series than the one read (tifffile's series:
    pages of other sizes or types, a thumbnail, further images of a multi-image file)."""
    if not others:
        return []
    listed = ", ".join("×".join(map(str, s)) for s in others[:3]) + (", …" if len(others) > 3 else "")
    return [f"the TIFF holds {len(others) + 1} image series; only the first "
            f"({'×'.join(map(str, shape))}) was read, not {listed}: save each image as its own file"]


def _ome_spacing(xml: str | None):
    """(x, y, z) in mm from OME-XML PhysicalSize* (default unit µm); None entries when absent."""
    import xml.etree.ElementTree as ET

    if not xml:
        return None
    try:
        root = ET.fromstring(xml)
    except ET.ParseError:
        return None
    pixels = next((el for el in root.iter() if el.tag.endswith("Pixels")), None)
    if pixels is None:
        return None
    out = []
    for axis in "XYZ":
        size = pixels.get(f"PhysicalSize{axis}")
        scale = _UNIT_MM.get(pixels.get(f"PhysicalSize{axis}Unit", "µm").lower())
        try:
            value = float(size) * scale if size is not None and scale is not None else None
        except ValueError:
            value = None
        out.append(value if value is not None and np.isfinite(value) and value > 0 else None)
    return tuple(out)


def _xy_spacing(page, ij: dict):
    """(x, y) pixel size in mm from the resolution tags, or None when not stored."""
    tags = page.tags
    if "XResolution" not in tags or "YResolution" not in tags:
        return None
    unit = int(tags["ResolutionUnit"].value) if "ResolutionUnit" in tags else 2
    if unit == 2:
        per = 25.4
    elif unit == 3:
        per = 10.0
    else:
        per = _UNIT_MM.get(str(ij.get("unit", "")).lower())
        if per is None:
            return None
    out = []
    for name in ("XResolution", "YResolution"):
        num, den = tags[name].value
        if not num or not den:
            return None
        pixels_per_unit = num / den
        out.append(per / pixels_per_unit)
    if unit == 2 and out == [25.4, 25.4]:
        return None  # tifffile/PIL default 1 dpi: not a real measurement
    return out[0], out[1]
