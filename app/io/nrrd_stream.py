"""Streamed voxel reading and writing for ``.seg.nrrd`` files (:mod:`tagcast.io.seg_nrrd`).

pynrrd's ``nrrd.read`` gathers the whole decompressed payload in a growing ``bytearray`` and
then slices it (``decompressed[byte_skip:]``, a full copy even at byte skip 0): a label map was
held twice while reading, and a file with a seed layer (``(2, x, y, z)``, the layers interleaved
voxel by voxel) four times the label map, before its object layer was copied out again.  Here
the payload is decompressed piece by piece (``zlib.decompressobj``, 4 MiB at a time) straight
into preallocated per-layer arrays: the layers the caller keeps whole (``dense``) are written
into one ``(k, x·y·z)`` array, the seed layers (``sparse``, nearly all zeros) keep only their
non-zero voxels, and other layers are not kept at all.  Same values bit for bit, same byte
order as pynrrd's; a payload shorter or longer than the header's sizes raises pynrrd's own
message ("Size of the data does not equal the product of all the dimensions"), which
:func:`tagcast.io.validation.wrap_read_errors` turns into the "truncated" line.

Writing the other way round: :func:`write_gzip_layers` compresses a few z slices at a time
(the object labels and the seed layer interleaved per slab), so a save holds no stacked copy
and no ``tobytes`` copy of the whole payload; the bytes are those of
``gzip.compress(payload, 6, mtime=0)`` (one deflate stream fed in pieces, never flushed).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field

import numpy as np

#: bytes of compressed file read, and of voxels produced, per step
CHUNK = 1 << 22


@dataclass
class FileLayers:
    """A segmentation file's layers as read.  ``dense`` is ``(k, x, y, z)`` holding the file
    layers ``kept`` (in that order; each layer x fastest, as pynrrd's ``index_order="F"``);
    ``sparse`` maps each further layer read to its non-zero voxels (flat x-fastest indices,
    values); layers in neither were skipped."""

    count: int
    shape: tuple
    dense: np.ndarray | None
    kept: list
    sparse: dict = field(default_factory=dict)

    def nonzero(self, layer: int):
        """``(where, values)`` of a layer's non-zero voxels: ``where`` as ``np.nonzero`` gives it
        (a tuple of x, y, z index arrays), ``values`` in the file's dtype."""
        if layer in self.sparse:
            flat, values = self.sparse[layer]
            return np.unravel_index(flat, self.shape, order="F"), values
        arr = self.dense[self.kept.index(layer)]
        where = np.nonzero(arr)
        return where, arr[where]


def layer_count(header: dict) -> tuple[int, tuple]:
    """``(n_layers, (x, y, z))`` from a header's sizes: 3 axes = one layer, 4 = layers first."""
    sizes = [int(n) for n in header["sizes"]]
    return (1, tuple(sizes)) if len(sizes) == 3 else (sizes[0], tuple(sizes[1:]))


def streamable(header: dict, dtype: np.dtype) -> bool:
    """Whether :func:`read_layers` reads this payload: integer voxels of a 3D or 4D file in the
    header's own file, gzip or raw, no line or byte skip (everything else goes through pynrrd)."""
    encoding = str(header.get("encoding", "")).lower()
    skips = [header.get(k, 0) for k in ("line skip", "lineskip", "byte skip", "byteskip")]
    detached = any(k in header for k in ("data file", "datafile"))
    return (encoding in ("gzip", "gz", "raw") and not detached and all(int(s) == 0 for s in skips)
            and len(header.get("sizes", ())) in (3, 4) and np.dtype(dtype).kind in "iub")


def read_layers(fh, header: dict, dtype: np.dtype, dense, sparse=()) -> FileLayers:
    """The layers ``dense`` (kept whole) and ``sparse`` (non-zero voxels only) of the payload that
    starts at ``fh``'s position (see :func:`streamable`); other layers are decoded and dropped."""
    n, shape = layer_count(header)
    dense, sparse = [int(v) for v in dense], [int(v) for v in sparse]
    voxels = int(np.prod(shape, dtype=np.int64))
    dtype = np.dtype(dtype)
    rows = np.empty((len(dense), voxels), dtype)
    pieces = _payload(fh, str(header.get("encoding")).lower(), n * voxels * dtype.itemsize,
                      dtype.itemsize)
    found = {layer: [] for layer in sparse}
    if n == 1 and dense == [0]:       # one layer, kept: bytes straight into the array
        out, at = memoryview(rows.reshape(-1).view(np.uint8)), 0
        for piece in pieces:
            out[at:at + len(piece)] = piece
            at += len(piece)
    else:
        _split_records(pieces, n, dtype, rows, dense, found)
    layers = rows.reshape((len(dense),) + shape[::-1]).transpose(0, 3, 2, 1)
    return FileLayers(n, shape, layers, dense,
                      {layer: _joined(parts, dtype) for layer, parts in found.items()})


def _split_records(pieces, n: int, dtype: np.dtype, rows: np.ndarray, dense, found) -> None:
    """Voxel records (``n`` layer values each, layers fastest) into ``rows`` / ``found``."""
    record = n * dtype.itemsize
    carry, at = b"", 0
    for piece in pieces:
        if carry:
            piece = carry + piece
        m = len(piece) // record
        carry = piece[m * record:]
        if not m:
            continue
        block = np.frombuffer(piece, dtype, count=m * n).reshape(m, n)
        for i, layer in enumerate(dense):
            rows[i, at:at + m] = block[:, layer]
        for layer, parts in found.items():
            col = block[:, layer]
            nz = np.flatnonzero(col)
            if nz.size:
                parts.append((nz + at, col[nz].copy()))
        at += m


def _joined(parts, dtype):
    if not parts:
        return np.zeros(0, np.int64), np.zeros(0, dtype)
    return (np.concatenate([p[0] for p in parts]).astype(np.int64, copy=False),
            np.concatenate([p[1] for p in parts]))


def _size_error(want: int, got: int) -> ValueError:
    # pynrrd's wording (in elements there, bytes here): wrap_read_errors says "truncated"
    return ValueError("Size of the data does not equal the product of all the dimensions: "
                      f"{want}-{got}={want - got} bytes")


def _payload(fh, encoding: str, total: int, itemsize: int):
    """The voxel bytes, ``total`` of them, in pieces of at most :data:`CHUNK`."""
    got = 0
    if encoding == "raw":
        while got < total:
            piece = fh.read(min(CHUNK, total - got))
            if not piece:
                break
            got += len(piece)
            yield piece
        if got < total or len(fh.read(itemsize)) == itemsize:   # (np.fromfile reads to the end)
            raise _size_error(total, got if got < total else total + itemsize)
        return
    d = zlib.decompressobj(zlib.MAX_WBITS | 16)     # gzip, the first member (as pynrrd)
    while got < total and not d.eof:
        data = d.unconsumed_tail or fh.read(CHUNK)
        if not data:
            break
        piece = d.decompress(data, min(CHUNK, total - got))
        if piece:
            got += len(piece)
            yield piece
    if got < total:
        raise _size_error(total, got)
    if _more_output(d, fh):
        raise _size_error(total, total + 1)


def _more_output(d, fh) -> bool:
    """Whether the gzip member goes on past the header's sizes."""
    while not d.eof:
        data = d.unconsumed_tail or fh.read(CHUNK)
        if not data:
            return False
        if d.decompress(data, 1):
            return True
    return False


# ---- writing ---------------------------------------------------------------------------------
def write_gzip_layers(fh, layers, dtype: np.dtype, level: int = 6) -> None:
    """Write ``layers`` (a list of (x, y, z) arrays on one grid) as the gzip payload of an NRRD
    of sizes ``(len(layers), x, y, z)`` (one layer: ``(x, y, z)``), little-endian ``dtype``,
    x fastest: a few z slices at a time, so no copy of the whole payload is made."""
    dtype = np.dtype(dtype).newbyteorder("<")
    shape = layers[0].shape
    comp = zlib.compressobj(level, zlib.DEFLATED, zlib.MAX_WBITS | 16)
    per_slice = max(1, shape[0] * shape[1] * len(layers) * dtype.itemsize)
    step = max(1, CHUNK // per_slice)
    for z0 in range(0, shape[2], step):
        z1 = min(z0 + step, shape[2])
        slab = np.empty((z1 - z0, shape[1], shape[0], len(layers)), dtype)   # C order = layer,
        for i, layer in enumerate(layers):                                   # x, y, z fastest first
            slab[..., i] = np.asarray(layer[:, :, z0:z1]).T
        fh.write(comp.compress(slab.data))
    fh.write(comp.flush())
