"""MetaImage (``.mha`` one file, ``.mhd`` header + data file): ITK's format, read and write.

A small reader/writer on the documented format (ITK MetaIO): a text header of ``Key = Value``
lines, ``ElementDataFile`` last, then the voxels (``LOCAL``: in the same file; else a file name
next to the header).  Voxels are x-fastest, optionally zlib-compressed (``CompressedData``).
Geometry: ``ElementSpacing``, ``Offset`` (alias ``Position``/``Origin``) and ``TransformMatrix``
(alias ``Rotation``/``Orientation``), which lists the direction of index axis 0, then 1, then 2
— in ITK's physical space, LPS.  Why not SimpleITK: its wheel is 53 MB (264 MB installed) for
what these 250 lines do; ``benchmarks/metaimage_bench.py`` compares the two when it is there.

Not supported (clear error): ``ElementDataFile = LIST`` or a slice-file pattern, more than one
channel, ``BinaryData = False`` (ASCII voxels).
"""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np

from tagcast.errors import TagcastError
from tagcast.io.geometry import LPS_TO_RAS
from tagcast.io.validation import RawImage, check_claimed_size, wrap_read_errors

ELEMENT_TYPES = {
    "MET_UCHAR": "u1", "MET_CHAR": "i1", "MET_USHORT": "u2", "MET_SHORT": "i2",
    "MET_UINT": "u4", "MET_INT": "i4", "MET_ULONG": "u4", "MET_LONG": "i4",
    "MET_ULONG_LONG": "u8", "MET_LONG_LONG": "i8", "MET_FLOAT": "f4", "MET_DOUBLE": "f8",
}
_WRITE_TYPES = {"u1": "MET_UCHAR", "i1": "MET_CHAR", "u2": "MET_USHORT", "i2": "MET_SHORT",
                "u4": "MET_UINT", "i4": "MET_INT", "u8": "MET_ULONG_LONG", "i8": "MET_LONG_LONG",
                "f4": "MET_FLOAT", "f8": "MET_DOUBLE"}
_MAX_HEADER = 1 << 16


# ---- reading ---------------------------------------------------------------------------------
def read_header(path: Path) -> tuple[dict[str, str], int]:
    """The header fields (keys as written) and the byte offset where the ``LOCAL`` data starts."""
    with open(path, "rb") as fh:
        head = fh.read(_MAX_HEADER)
    fields: dict[str, str] = {}
    pos = 0
    while pos < len(head):
        end = head.find(b"\n", pos)
        if end < 0:
            end = len(head)
        raw_line = head[pos:end]
        pos = end + 1
        if any(b < 32 and b not in (9, 13) for b in raw_line):
            break  # binary bytes: the voxels began without an ElementDataFile line
        line = raw_line.decode("latin-1").strip()
        if not line:
            continue
        key, sep, value = line.partition("=")
        if not sep:
            raise TagcastError(f"MetaImage header line {line[:60]!r} is not 'Key = Value'", path=path)
        fields[key.strip()] = value.strip()
        if key.strip() == "ElementDataFile":
            return fields, pos
    raise TagcastError("not a MetaImage header: no 'ElementDataFile' line (it must end the header)",
                       path=path)


def read(path: Path) -> RawImage:
    """Read a MetaImage file into file axis order (x, y, z) with a RAS affine."""
    fields, data_offset = read_header(path)
    ndim = _int_field(fields, "NDims", path)
    if ndim not in (2, 3):
        raise TagcastError(f"NDims = {ndim}: tagcast reads 2D and 3D MetaImages", path=path)
    dims = _numbers(fields, "DimSize", ndim, path, int)
    if any(d <= 0 for d in dims):
        raise TagcastError(f"DimSize {fields['DimSize']!r} must be positive", path=path)
    voxels = 1
    for d in dims:            # Python ints: 4294967296² × 4 must not wrap around in int64
        voxels *= d
    if voxels > 2 ** 40:
        raise TagcastError(f"DimSize {fields['DimSize']!r} claims {voxels} voxels; the header is "
                           "corrupt", path=path)
    channels = _int_field(fields, "ElementNumberOfChannels", path) \
        if fields.get("ElementNumberOfChannels") else 1
    if channels != 1:
        raise TagcastError(f"ElementNumberOfChannels = {channels}: tagcast needs one scalar "
                           "channel; extract one first", path=path)
    etype = fields.get("ElementType", "")
    if etype not in ELEMENT_TYPES:
        raise TagcastError(f"ElementType {etype!r} is not supported; use one of "
                           f"{', '.join(ELEMENT_TYPES)}", path=path)
    if fields.get("BinaryData", "True").lower() == "false":
        raise TagcastError("BinaryData = False (ASCII voxels) is not supported; save as binary",
                           path=path)
    msb = _bool(fields.get("BinaryDataByteOrderMSB", fields.get("ElementByteOrderMSB", "False")))
    dtype = np.dtype(ELEMENT_TYPES[etype]).newbyteorder(">" if msb else "<")
    spacing = _numbers(fields, "ElementSpacing", ndim, path, float, default=[1.0] * ndim)
    origin = _numbers(fields, _first_key(fields, ("Offset", "Position", "Origin")), ndim, path,
                      float, default=[0.0] * ndim)
    matrix = _numbers(fields, _first_key(fields, ("TransformMatrix", "Rotation", "Orientation")),
                      ndim * ndim, path, float, default=list(np.eye(ndim).ravel()))
    nbytes = int(np.prod(dims, dtype=np.int64)) * dtype.itemsize
    with wrap_read_errors(path, "MetaImage"):
        flat = _voxels(path, fields, data_offset, nbytes, dtype)
    if flat.nbytes != nbytes:
        raise TagcastError(f"truncated: the header says {nbytes} bytes of voxel data but "
                           f"{flat.nbytes} are there; re-export the file", path=path)
    # x fastest on disk = Fortran order: a view, no copy; byte-swapped only for MSB files
    data = flat.reshape(dims, order="F").astype(dtype.newbyteorder("="), copy=False)
    affine = _ras_affine(np.asarray(matrix).reshape(ndim, ndim), spacing, origin)
    if ndim == 2:
        data = data[:, :, None]
    meta = {"format": "MetaImage", "source_dtype": str(data.dtype)}
    orientation = fields.get("AnatomicalOrientation")
    if orientation:
        meta["metaimage_orientation"] = orientation
    return RawImage(data=data, affine=affine, metadata=meta)


def _voxels(path: Path, fields: dict, data_offset: int, nbytes: int, dtype) -> np.ndarray:
    """The voxels as a flat writable array, from the same file or the data file it names."""
    name = fields["ElementDataFile"]
    if name.upper() == "LIST" or ("%" in name and len(name.split()) >= 4):  # "img%03d.raw 1 9 1"
        raise TagcastError(f"ElementDataFile = {name!r} (one file per slice) is not supported; "
                           "save as one .mha", path=path)
    if name.upper() == "LOCAL":
        source, offset = path, data_offset
    else:
        source = Path(name) if Path(name).is_absolute() else path.parent / name
        if not source.exists():
            raise TagcastError(f"the data file {name} it names is missing", path=path)
        if not source.is_file():   # /dev/zero, a FIFO, a folder: never a voxel file
            raise TagcastError(f"the data file {name} it names is not a regular file (a device, "
                               "pipe or folder)", path=path)
        offset = 0
    header_size = _int_field(fields, "HeaderSize", path) if fields.get("HeaderSize") else 0
    compressed = _bool(fields.get("CompressedData", "False"))
    size = source.stat().st_size
    if header_size == -1 and not compressed:  # -1: the voxels are the last bytes of the file
        offset = size - nbytes
    elif header_size > 0:
        offset += header_size
    check_claimed_size(path, nbytes, size - offset, compressed=compressed)
    if not compressed:
        return np.fromfile(source, dtype, count=nbytes // dtype.itemsize, offset=max(offset, 0))
    raw = _inflate(source, max(offset, 0), nbytes)
    return raw[: raw.size - raw.size % dtype.itemsize].view(dtype)


#: compressed bytes read per step of :func:`_inflate` (also the step of its reading progress)
INFLATE_CHUNK = 1 << 22


def _inflate(source: Path, offset: int, nbytes: int, chunk: int | None = None) -> np.ndarray:
    """zlib-decompress at most ``nbytes`` into one preallocated array, 4 MB of input at a time.

    Peak memory is the volume plus a chunk, not compressed + decompressed + a copy; and it stops
    at ``nbytes``, so a corrupt stream cannot inflate without bound.
    """
    from tagcast.progress import ProgressReader, open_for_reading

    chunk = int(chunk or INFLATE_CHUNK)
    out = np.empty(nbytes, np.uint8)
    pos = 0
    inflater = zlib.decompressobj()
    with open_for_reading(source) as fh:   # reports progress while a hook is set
        fh.seek(offset)
        pending = b""
        while pos < nbytes:
            pending = pending or fh.read(chunk)
            if not pending:
                break
            piece = inflater.decompress(pending, min(nbytes - pos, 1 << 24))
            pending = inflater.unconsumed_tail
            out[pos:pos + len(piece)] = np.frombuffer(piece, np.uint8)
            pos += len(piece)
            if inflater.eof:
                break
        if isinstance(fh, ProgressReader):
            fh.finish()
    return out[:pos]  # shorter when the stream was truncated: the caller's size check names it


def _ras_affine(matrix: np.ndarray, spacing, origin) -> np.ndarray:
    """4×4 RAS affine from MetaIO's per-axis direction rows, spacing and origin (LPS)."""
    n = len(spacing)
    lps = np.eye(4)
    dirs = np.eye(3)
    dirs[:n, :n] = matrix.T  # columns: directions of index axes
    lps[:3, :3] = dirs * np.array(list(spacing) + [1.0] * (3 - n))[None, :]
    lps[:n, 3] = origin
    return LPS_TO_RAS @ lps


# ---- writing ---------------------------------------------------------------------------------
def header_text(data: np.ndarray, affine: np.ndarray, data_file: str = "LOCAL", *,
                compressed_size: int | None = None) -> str:
    """The MetaImage header for ``data`` (3D, x-y-z) on the RAS grid ``affine``."""
    lps = LPS_TO_RAS @ np.asarray(affine, float)
    spacing = np.sqrt((lps[:3, :3] ** 2).sum(axis=0))
    dirs = lps[:3, :3] / spacing[None, :]
    kind = np.dtype(data.dtype).str[1:]
    if kind not in _WRITE_TYPES:
        raise TagcastError(f"MetaImage cannot hold {data.dtype} voxels")
    lines = [
        "ObjectType = Image", "NDims = 3", "BinaryData = True", "BinaryDataByteOrderMSB = False",
        f"CompressedData = {'True' if compressed_size is not None else 'False'}",
    ]
    if compressed_size is not None:
        lines.append(f"CompressedDataSize = {compressed_size}")
    lines += [
        "TransformMatrix = " + " ".join(_num(v) for v in dirs.T.ravel()),
        "Offset = " + " ".join(_num(v) for v in lps[:3, 3]),
        "CenterOfRotation = 0 0 0",
        "ElementSpacing = " + " ".join(_num(v) for v in spacing),
        "DimSize = " + " ".join(str(int(n)) for n in data.shape),
        f"ElementType = {_WRITE_TYPES[kind]}",
        f"ElementDataFile = {data_file}",
    ]
    return "\n".join(lines) + "\n"


def encode(data: np.ndarray) -> bytes:
    """x-fastest little-endian voxel bytes, zlib-compressed.

    Level 1: on a 256³ CT-like int16 volume it is 4.4× faster than level 6 (0.56 vs 2.47 s CPU)
    for a 3 % larger file (56.7 vs 54.8 % of the raw size).
    """
    arr = np.asarray(data)
    arr = arr.astype(arr.dtype.newbyteorder("<"), copy=False)
    return zlib.compress(np.asfortranarray(arr).tobytes(order="F"), 1)


def write(data: np.ndarray, affine: np.ndarray, tmp_path: Path) -> None:
    """Write ``data`` (3D, RAS grid) as a compressed one-file MetaImage (``.mha``)."""
    blob = encode(data)
    with open(tmp_path, "wb") as fh:
        fh.write(header_text(np.asarray(data), affine, compressed_size=len(blob)).encode("ascii"))
        fh.write(blob)


def write_detached(data: np.ndarray, affine: np.ndarray, path, *, force: bool = False) -> Path:
    """Write ``NAME.mhd`` (header) + ``NAME.zraw`` (compressed voxels), each atomically.

    Both targets are checked before anything is written; the data file goes first, so a
    header never names a file that is not there.
    """
    from tagcast.atomic import atomic_write, atomic_write_text

    header_path = Path(path).expanduser()
    data_path = header_path.with_suffix(".zraw")
    for target in (header_path, data_path):
        if target.exists() and not force:
            raise TagcastError("already exists; use --force to overwrite it", path=target)
    blob = encode(data)
    atomic_write(data_path, lambda tmp: tmp.write_bytes(blob), force=force)
    text = header_text(np.asarray(data), affine, data_path.name, compressed_size=len(blob))
    try:
        return atomic_write_text(header_path, text, force=force)
    except BaseException:   # a failed or interrupted (Ctrl+C) header: no voxel file without one
        data_path.unlink(missing_ok=True)
        raise


# ---- small parsers ---------------------------------------------------------------------------
def _first_key(fields: dict, keys) -> str:
    return next((k for k in keys if k in fields), keys[0])


def _numbers(fields: dict, key: str, n: int, path, kind, default=None) -> list:
    if key not in fields:
        if default is None:
            raise TagcastError(f"the MetaImage header has no {key}", path=path)
        return list(default)
    parts = fields[key].split()
    try:
        if kind is int:   # whole numbers only, and of a sane length (no inf, 1e300, 5000 digits)
            vals = [int(p) if len(p) <= 18 and p.lstrip("+-").isdigit() else None for p in parts]
        else:
            vals = [kind(p) for p in parts]
    except (ValueError, OverflowError):
        vals = []
    if len(vals) != n or any(v is None for v in vals) or not all(np.isfinite(vals)):
        shown = fields[key] if len(fields[key]) <= 60 else fields[key][:60] + "…"
        whole = " (whole ones)" if kind is int else ""
        raise TagcastError(f"{key} = {shown!r}: need {n} numbers{whole}", path=path)
    return vals


def _int_field(fields: dict, key: str, path) -> int:
    return _numbers(fields, key, 1, path, int)[0]


def _bool(text: str) -> bool:
    return str(text).strip().lower() in ("true", "1", "yes")


def _num(v: float) -> str:
    return f"{float(v):.17g}"
