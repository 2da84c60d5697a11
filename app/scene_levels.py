"""The coarse label levels of a saved scene, kept so that reopening it does not rebuild them.

Opening a scene of a big OME-Zarr with its full-resolution segmentation (:func:`tagcast.
scene_open.open_zarr_with_labels`) decodes the whole ``.seg.nrrd``, checks and counts it and
halves it down to the levels the GPU budget shows (the target level of the refinement and the
coarse level drawn first): 10–13 CPU s for a 1 GB CT, of which the level-0 work is ~6 s —
and all of it again on every reopen.  The levels made are the same every time for the same
segmentation, so the first open stores them and the next opens read them instead of level 0.

Where: the user's pyramid cache (:mod:`tagcast.io.pyramid_cache`: capped, least recently used
out, every file written atomically and fsynced), not a file beside the scene — an open never
writes into the user's folders, and a scene moved or copied opens as before (its levels are
made once more).  Each level is an entry ``level<L>.npy`` (the compact IDs, memory-mapped
copy-on-write on reading: edits stay in memory) and ``level<L>.table.npz`` (the value table,
affine, spacing, the labels' metadata as JSON, and a BLAKE2 digest of the IDs).

Never stale: the entry's key is the segmentation file's identity (resolved path, size, mtime
in ns) *and* its SHA-256 — the one the manifest records and :func:`tagcast.scene_file.
read_scene` has checked against the file — plus the image's level grids and the pyramid rule's
version; a scene saved again (another hash), a segmentation replaced, another image or another
rule give another key.  On reading, each level's shape, dtype and digest must be what was
stored (else it is rebuilt from level 0, the entry removed with a warning).  A manifest
without a hash (saved before hashes were) is never served from the cache.  Only levels coarser
than 0 are kept: where the plan refines to level 0 (it fits the budget) the file is read.
"""

from __future__ import annotations

import hashlib
import json

import numpy as np

#: the cache entry's kind (with its version: a change of what is stored gives other keys)
KIND = "scene-label-levels-1"


def cache_key(scene, levels):
    """``(cache, key)`` of the label levels of ``scene`` (a :class:`~tagcast.scene_file.
    SceneFile`) on an image with ``levels`` ((shape, affine) per level), or ``(None, None)``:
    no segmentation, no recorded hash, the cache off, or the file written just now."""
    from tagcast.io.pyramid_cache import default_cache

    digest = getattr(scene, "segmentation_sha256", None)
    cache = default_cache()
    if scene.segmentation is None or not digest or cache is None:
        return None, None
    grids = [[[int(n) for n in shape], np.asarray(affine, float).round(9).tolist()]
             for shape, affine in levels]
    key = cache.key(scene.segmentation, kind=KIND, sha256=str(digest).lower(), grids=grids)
    return (cache, key) if key is not None else (None, None)


def load_level(cache, key, level: int):
    """The LabelVolume stored as ``level`` of entry ``key``, or None (not there, or damaged:
    then the entry goes, with the cache's warning)."""
    from tagcast.model.labels import LabelVolume

    table = cache.load_arrays(key, level, "table")
    if table is None:
        return None
    try:
        shape = tuple(int(n) for n in table["shape"])
        dtype = np.dtype(str(table["dtype"]))
        meta = _decode(json.loads(bytes(table["metadata"]).decode("utf-8")))
        path = str(table["path"]) if "path" in table else None
    except (KeyError, ValueError, TypeError) as err:
        cache.warn(f"pyramid cache entry {key} has a damaged label table ({err}); removed, the "
                   "levels are made again")
        cache.drop(key)
        return None
    ids = cache.load(key, level, shape=shape, dtype=dtype, writable=True)
    if ids is None:
        return None
    if _digest(ids) != bytes(table["digest"]):
        cache.warn(f"pyramid cache entry {key} level {level} is not what was stored; removed, "
                   "the levels are made again")
        cache.drop(key)
        return None
    return LabelVolume(ids=ids, values=np.asarray(table["values"], np.int64),
                       affine=np.asarray(table["affine"], float),
                       spacing=tuple(float(v) for v in table["spacing"]), path=path,
                       metadata=meta)


def store_level(cache, key, level: int, labels) -> bool:
    """Keep ``labels`` (a coarser level, > 0) as ``level`` of entry ``key``; False when it was
    not stored (metadata this module cannot write exactly, or the cache refused)."""
    try:
        meta = json.dumps(_encode(labels.metadata), sort_keys=True)
    except _Uncacheable:
        return False
    ids = np.asarray(labels.ids)
    if not cache.store(key, level, ids):
        return False
    table = {"values": np.asarray(labels.values, np.int64), "affine": np.asarray(labels.affine, float),
             "spacing": np.asarray(labels.spacing, float), "shape": np.asarray(ids.shape, np.int64),
             "dtype": np.asarray(str(ids.dtype)), "digest": np.frombuffer(_digest(ids), np.uint8),
             "metadata": np.frombuffer(meta.encode("utf-8"), np.uint8)}
    if labels.path is not None:
        table["path"] = np.asarray(str(labels.path))
    return cache.store_arrays(key, level, "table", table)


def _digest(ids: np.ndarray) -> bytes:
    """BLAKE2b of the IDs in memory order (a level as stored, C or Fortran)."""
    from tagcast.model.layout import flat_in_memory_order

    h = hashlib.blake2b(digest_size=32)
    flat = flat_in_memory_order(np.asarray(ids))
    for a in range(0, flat.size, 1 << 26):
        h.update(memoryview(np.ascontiguousarray(flat[a:a + (1 << 26)])))
    return h.digest()


# ---- the labels' metadata as JSON, exactly --------------------------------------------------

class _Uncacheable(Exception):
    """Metadata holding a value this module does not write (then nothing is cached)."""


def _encode(value):
    from tagcast.io.source_grid import SourceGrid
    from tagcast.model.lut import LookupTable

    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, np.generic):
        return {"__scalar__": value.item(), "dtype": str(value.dtype)}
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "biuf" or value.size > 4096:
            raise _Uncacheable(value.dtype)
        return {"__array__": value.tolist(), "dtype": str(value.dtype), "shape": list(value.shape)}
    if isinstance(value, tuple):
        return {"__tuple__": [_encode(v) for v in value]}
    if isinstance(value, list):
        return [_encode(v) for v in value]
    if isinstance(value, dict):
        if not all(isinstance(k, str) for k in value) or any(k.startswith("__") for k in value):
            raise _Uncacheable("keys")
        return {k: _encode(v) for k, v in value.items()}
    if isinstance(value, LookupTable):
        return {"__lut__": value.to_dict()}
    if isinstance(value, SourceGrid):
        return {"__source_grid__": {k: _encode(getattr(value, k)) for k in _GRID_FIELDS}}
    raise _Uncacheable(type(value).__name__)


_GRID_FIELDS = ("shape", "affine", "canonical_shape", "canonical_affine", "format", "header")


def _decode(value):
    if isinstance(value, list):
        return [_decode(v) for v in value]
    if not isinstance(value, dict):
        return value
    if "__scalar__" in value:
        return np.dtype(value["dtype"]).type(value["__scalar__"])
    if "__array__" in value:
        return np.asarray(value["__array__"], value["dtype"]).reshape(value["shape"])
    if "__tuple__" in value:
        return tuple(_decode(v) for v in value["__tuple__"])
    if "__lut__" in value:
        from tagcast.model.lut import LookupTable

        return LookupTable.from_dict(value["__lut__"])
    if "__source_grid__" in value:
        from tagcast.io.source_grid import SourceGrid

        return SourceGrid(**{k: _decode(v) for k, v in value["__source_grid__"].items()})
    return {k: _decode(v) for k, v in value.items()}
