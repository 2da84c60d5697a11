"""Label volumes: file label values ↔ the compact ID range the GPU uses.

Label files hold any integers — uint32 instance labels from microscopy, sparse organ codes,
negative values.  The renderer wants a compact range 0..N (R8UI when N ≤ 255, else R16UI).
Compact ID 0 is always "anonymous" (context) and always stands for the file value 0, whether or
not 0 occurs; every other distinct value gets 1..N in increasing order.  Everything a user
touches (CLI ``--focus``, LUT files, the panel, written label files) speaks the file's own values;
only the GPU and the hot loops see compact IDs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from tagcast.errors import TagcastError
from tagcast.model.volume import file_mapping, release_pages

MAX_COMPACT_IDS = 65535  # R16UI


@dataclass
class LabelVolume:
    """Integer labels on a volume's grid.

    Attributes
    ----------
    ids : ndarray of uint8 or uint16
        Compact IDs, same spatial shape and axis order as the volume (RAS+ x, y, z for 3D).
    values : ndarray of int64
        ``values[c]`` is the file label value of compact ID ``c``; ``values[0] == 0``.
    affine : ndarray (4, 4)
        Voxel index → RAS mm (equal to the reference volume's within tolerance).
    spacing : tuple of float
    path : str or None
    metadata : dict
    """

    ids: np.ndarray
    values: np.ndarray
    affine: np.ndarray
    spacing: tuple[float, ...]
    path: str | None = None
    metadata: dict = field(default_factory=dict)

    @property
    def n_ids(self) -> int:
        """Number of compact IDs including 0."""
        return int(len(self.values))

    def compact_of(self, value: int) -> int:
        """Compact ID of a file label value; raises TagcastError if the value is absent."""
        idx = int(np.searchsorted(self.values[1:], value)) + 1
        if value == 0:
            return 0
        if idx >= len(self.values) or self.values[idx] != value:
            raise TagcastError(f"label {value} does not occur in the labels "
                               f"(present: {_preview(self.values[1:])})", path=self.path)
        return idx

    def original(self) -> np.ndarray:
        """The labels in file values (int64 unless they fit a smaller dtype of the source)."""
        dtype = np.dtype(self.metadata.get("source_dtype", "int64"))
        return self.values.astype(dtype)[self.ids]

    def counts(self) -> np.ndarray:
        """Voxel count per compact ID (length ``n_ids``); one chunked pass, no copy of ``ids``."""
        ids = np.asarray(self.ids)
        if ids.dtype not in (np.uint8, np.uint16):
            return np.bincount(ids.ravel(), minlength=self.n_ids)
        flat = _flat_in_memory_order(ids)
        hits = np.zeros(1 << (8 * ids.dtype.itemsize), np.int64)
        for a in range(0, flat.size, _CHUNK):
            _histogram(flat[a:a + _CHUNK], hits)
            release_pages(ids)
        return hits[:max(self.n_ids, int(np.flatnonzero(hits)[-1]) + 1 if hits.any() else 0)]


#: LabelVolume attribute (not a field: ``dataclasses.replace`` drops it) holding the voxel
#: counts per compact ID known from the read that made the labels, taken once
_READ_COUNTS = "_read_counts"


def remember_read_counts(labels: LabelVolume, counts: np.ndarray) -> None:
    """Keep ``counts`` (voxels per compact ID, what :meth:`LabelVolume.counts` would return)
    with ``labels``, made from the file's value histogram during the read, for the one caller
    that needs them right after (:func:`take_read_counts`)."""
    import weakref

    # weak: an ID array the labels later let go of (a uint16 copy, an edit) is not kept alive
    object.__setattr__(labels, _READ_COUNTS, (weakref.ref(labels.ids), weakref.ref(labels.values),
                                              np.asarray(counts)))


def take_read_counts(labels: LabelVolume) -> np.ndarray | None:
    """The counts :func:`remember_read_counts` kept with ``labels`` — removed as they are
    taken (an edit after the read would make them stale), and only while ``labels`` still holds
    the ID array and value table they were counted for; else None (count them)."""
    kept = labels.__dict__.pop(_READ_COUNTS, None)
    if kept is None or kept[0]() is not labels.ids or kept[1]() is not labels.values:
        return None
    return kept[2]


def compact_labels(labels: np.ndarray, *, histogram: np.ndarray | None = None,
                   owned: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Map integer labels to compact IDs.

    Returns ``(ids, values)`` with ``values[0] == 0`` and ``values[ids] == labels``.
    ``histogram`` (uint8/uint16 labels only): the voxel count of every value 0 … 2^bits − 1, as
    :func:`label_histogram` returns it — known from an earlier read of the same file, it saves
    the pass over the data (a big file that is already compact is then not read at all).
    ``owned``: nothing else holds ``labels`` (an array just decoded from a compressed file):
    already compact, it becomes the IDs itself instead of a copy.

    >>> ids, values = compact_labels(np.array([[0, 70000], [-3, 70000]]))
    >>> ids.tolist(), values.tolist()
    ([[0, 2], [1, 2]], [0, -3, 70000])
    """
    labels = np.asarray(labels)
    if labels.dtype.kind == "b":
        labels = labels.astype(np.uint8)
    if labels.dtype.kind not in "iu":
        if labels.dtype.kind == "f" and np.all(np.isfinite(labels)) and np.all(labels == np.round(labels)):
            labels = labels.astype(np.int64)
        else:
            raise TagcastError(f"labels must be integers, got {labels.dtype} with non-integer values")
    if labels.dtype.kind == "u" and labels.dtype.itemsize <= 2 and labels.size:
        return _compact_small_unsigned(labels, histogram, owned)
    if labels.dtype == np.uint64 and labels.size and int(labels.max()) > np.iinfo(np.int64).max:
        raise TagcastError(f"label value {int(labels.max())} is above 2^63 - 1, the largest label "
                           "value tagcast keeps exactly; renumber the labels")
    uniq, inverse = np.unique(labels, return_inverse=True)
    nonzero = uniq[uniq != 0]
    # [0] of the values' own dtype: a Python 0 with uint64 values would make float64 (2^53+1 -> 2^53)
    values = np.concatenate([np.zeros(1, nonzero.dtype), nonzero]).astype(np.int64)
    if len(values) - 1 > MAX_COMPACT_IDS:
        raise TagcastError(f"{len(values) - 1} distinct labels; at most {MAX_COMPACT_IDS} are supported")
    # position of each unique value in `values`
    remap = np.searchsorted(nonzero, uniq) + 1
    remap[uniq == 0] = 0
    dtype = np.uint8 if len(values) <= 256 else np.uint16
    ids = remap.astype(dtype)[inverse.reshape(labels.shape)]
    return ids, values


#: elements per chunk of the chunked passes (bincount and remap work on 16 M voxels at a time,
#: so their int64/uint16 scratch stays ~128 MB however big the volume is)
_CHUNK = 1 << 24


@njit(cache=True, parallel=True)
def _histogram(flat, hits):
    """hits[v] += number of elements equal to v (per-thread tables, summed)."""
    n_threads = 8
    part = np.zeros((n_threads, hits.shape[0]), np.int64)
    size = flat.shape[0]
    for t in prange(n_threads):
        lo = size * t // n_threads
        hi = size * (t + 1) // n_threads
        for i in range(lo, hi):
            part[t, flat[i]] += 1
    for t in range(n_threads):
        for v in range(hits.shape[0]):
            hits[v] += part[t, v]


def _flat_in_memory_order(arr: np.ndarray) -> np.ndarray:
    """A 1-D view of ``arr`` in its memory order — also of a flipped or permuted view of a file
    map (a non-RAS file): :func:`tagcast.model.layout.flat_in_memory_order`, no copy."""
    from tagcast.model.layout import flat_in_memory_order

    return flat_in_memory_order(arr)


def label_histogram(labels: np.ndarray) -> np.ndarray:
    """Voxel count of every value of uint8/uint16 ``labels`` (length 2^bits): one chunked pass,
    the pages of a memory-mapped file released as it goes."""
    flat = _flat_in_memory_order(labels)
    hits = np.zeros(1 << (8 * labels.dtype.itemsize), np.int64)
    for a in range(0, flat.size, _CHUNK):
        _histogram(flat[a:a + _CHUNK], hits)  # np.bincount widens to int64 first: 8× the bytes
        release_pages(labels)
    return hits


def _compact_small_unsigned(labels: np.ndarray, hits: np.ndarray | None = None,
                            owned: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """uint8/uint16 labels: presence by a chunked bincount (one read of the data), remap by table.

    When the values are already compact (0..N with every value present) and the dtype is the
    one the GPU needs, the input itself is returned — no copy of a big (memory-mapped) volume.
    Otherwise the remapped array keeps the input's memory layout (C or Fortran order).
    ``hits``: the histogram, when already known (then the data is read only to remap).
    """
    size = 1 << (8 * labels.dtype.itemsize)
    if hits is None or len(hits) != size:
        hits = label_histogram(labels)
    flat = _flat_in_memory_order(labels)
    present = np.flatnonzero(hits)
    values = np.concatenate([[0], present[present != 0]]).astype(np.int64)
    dtype = np.uint8 if len(values) <= 256 else np.uint16
    if np.array_equal(values, np.arange(len(values))) and labels.dtype == dtype \
            and (owned or file_mapping(labels) is not None):
        # a copy-on-write file map (edits never reach the file or a caller), or an array
        # nobody else holds (a decoded .seg.nrrd: no second copy of the label map)
        return labels, values
    table = np.zeros(int(present[-1]) + 1, dtype)
    table[values] = np.arange(len(values))
    # laid out like the labels (the same axes reversed, for a flipped file map), so its flat
    # memory-order view pairs with `flat` element for element
    from tagcast.model.layout import empty_in_layout

    ids = empty_in_layout(labels, dtype)
    out = _flat_in_memory_order(ids)
    for a in range(0, flat.size, _CHUNK):
        np.take(table, flat[a:a + _CHUNK], out=out[a:a + _CHUNK])
        release_pages(labels)
    return ids, values


def labels_from_array(labels: np.ndarray, *, affine: np.ndarray, spacing, path=None,
                      metadata: dict | None = None, histogram: np.ndarray | None = None,
                      owned: bool = False) -> LabelVolume:
    """Build a LabelVolume from an integer array already on the canonical grid.

    ``histogram``, ``owned``: see :func:`compact_labels` (a known histogram of uint8/uint16
    ``labels``; an array nothing else holds, used as the IDs when already compact).
    """
    arr = np.asarray(labels)
    ids, values = compact_labels(arr, histogram=histogram, owned=owned)
    meta = dict(metadata or {})
    meta.setdefault("source_dtype", str(arr.dtype) if arr.dtype.kind in "iu" else "int64")
    return LabelVolume(ids=ids, values=values, affine=np.asarray(affine, float),
                       spacing=tuple(float(s) for s in spacing), path=path, metadata=meta)



def smallest_int_dtype(lo: int, hi: int) -> np.dtype:
    """The smallest integer dtype holding every value in [lo, hi] (unsigned preferred).

    >>> smallest_int_dtype(0, 300), smallest_int_dtype(-3, 70000)
    (dtype('uint16'), dtype('int32'))
    """
    for name in ("uint8", "int8", "uint16", "int16", "uint32", "int32", "int64"):
        info = np.iinfo(name)
        if info.min <= lo and hi <= info.max:
            return np.dtype(name)
    raise TagcastError(f"label values {lo}..{hi} do not fit a 64-bit integer")


# ---- the value table: unused slots, a new table, recompacting a block ---------------------------
# Deleting or merging objects in the editor keeps the compact IDs where they are: the gone values
# stay in the value table as **unused slots** (``labels.metadata["unused_values"]``), not listed
# as objects, not written as segments.  Taking a value out of the table would move every higher
# compact ID, i.e. rewrite the whole ID array and upload the whole ID texture; with the slot
# left, only the deleted/merged object's box changes.  A slot is taken again when its value is
# painted or created again, and the slots are dropped when the table must grow past 256 IDs.
UNUSED_KEY = "unused_values"  # labels.metadata: values kept only as compact-ID slots


def unused(labels: LabelVolume | None) -> frozenset:
    """Values of ``labels.values`` that are only slots (deleted or merged objects, no voxels)."""
    if labels is None:
        return frozenset()
    return frozenset(labels.metadata.get(UNUSED_KEY, ()))


def set_unused(labels: LabelVolume, values) -> None:
    """Record the unused slots of ``labels`` (only values of its table count)."""
    keep = frozenset(int(v) for v in values) & frozenset(int(v) for v in labels.values[1:])
    if keep:
        labels.metadata[UNUSED_KEY] = keep
    else:
        labels.metadata.pop(UNUSED_KEY, None)


def has_object(labels: LabelVolume | None, value: int) -> bool:
    """Whether ``value`` is an object of ``labels`` (in the table and not an unused slot)."""
    return (labels is not None and int(value) in labels.values[1:]
            and int(value) not in unused(labels))


def set_values(labels: LabelVolume, values: np.ndarray) -> bool:
    """Give ``labels`` the value table ``values`` (sorted, values[0] == 0), remapping the compact
    IDs of the values both tables hold.  Returns True when IDs were rewritten (full upload)."""
    old = labels.values
    values = np.asarray(values, np.int64)
    if len(values) - 1 > MAX_COMPACT_IDS:
        raise TagcastError(f"{len(values) - 1} objects; at most {MAX_COMPACT_IDS} are supported")
    n = min(len(old), len(values))
    rewrite = not np.array_equal(old[:n], values[:n])
    if len(values) > 256 and labels.ids.dtype == np.uint8:
        labels.ids = labels.ids.astype(np.uint16)
        rewrite = True
    if rewrite:
        pos = np.searchsorted(values, old)
        pos = np.minimum(pos, len(values) - 1)
        table = np.where(values[pos] == old, pos, 0).astype(labels.ids.dtype)
        labels.ids[...] = table[labels.ids]
    labels.values = values
    return rewrite


def recompact(block: np.ndarray, values_from: np.ndarray, values_to: np.ndarray) -> np.ndarray:
    """A block of compact IDs of ``values_from`` in the compact IDs of ``values_to`` (a value
    that ``values_to`` lacks becomes 0; such voxels are always rewritten by the block itself)."""
    pos = np.minimum(np.searchsorted(values_to, values_from), len(values_to) - 1)
    table = np.where(values_to[pos] == values_from, pos, 0)
    dtype = np.uint8 if len(values_to) <= 256 else np.uint16
    return table.astype(dtype)[block]

def _preview(values: np.ndarray, n: int = 8) -> str:
    vals = [str(int(v)) for v in values[:n]]
    return ", ".join(vals) + (", …" if len(values) > n else "") if vals else "none"
