"""Multi-resolution levels of a volume and its labels (numpy, one numba kernel; no GL).

Level 0 is the data itself; level L+1 halves every axis of level L (ceil: an odd edge repeats its
last plane).  Intensity is averaged over each 2×2×2 block.  Labels are never averaged (the mean
of IDs 3 and 5 is an object that does not exist): each block takes the ID, among those present
in it, with the highest *priority*, and the priority is rarity — the object with the fewest
voxels in the whole volume wins.  So a thin vessel running through a big organ keeps a voxel in
every block it touches at every level (it is rarer than the organ), the background (0, lowest
priority) never eats an object, and no level holds an ID its block did not hold.  The price is
that rare objects grow by up to one coarse voxel; the coarse levels are for overview and for
fitting a memory budget, full resolution comes back as soon as it fits.

A coarse voxel (i, j, k) of level L covers level-0 voxels 2^L·i … 2^L·i + 2^L − 1, so its centre
sits at 2^L·i + (2^L − 1)/2: :func:`level_affine` says so in the affine.

Anchors: neuroglancer's multiscale volumes (each scale halves the resolution, segmentations by
a mode-like rule), OME-Zarr NGFF multiscales (scale + translation per level).
"""

from __future__ import annotations

import numpy as np

from tagcast.errors import TagcastError
from tagcast.model.layout import memory_order

#: version of the level-building rules below; part of every pyramid cache key
#: (:mod:`tagcast.io.pyramid_cache`), so changing a rule must bump it
PYRAMID_RULE_VERSION = 1


def level_shape(shape, level: int) -> tuple[int, ...]:
    """Shape of pyramid ``level`` of a volume of ``shape`` (ceil-halving per level)."""
    out = tuple(int(n) for n in shape)
    for _ in range(int(level)):
        out = tuple(-(-n // 2) for n in out)
    return out


def level_affine(affine: np.ndarray, level: int) -> np.ndarray:
    """Voxel → mm affine of ``level`` given level 0's (voxel centres of 2^L blocks)."""
    s = float(2 ** int(level))
    step = np.eye(4)
    step[:3, :3] *= s
    step[:3, 3] = (s - 1.0) / 2.0
    return np.asarray(affine, float) @ step


def _pad_even(a: np.ndarray, fill=None) -> np.ndarray:
    pad = [(0, n % 2) for n in a.shape]
    if not any(p[1] for p in pad):
        return a
    if fill is None:
        return np.pad(a, pad, mode="edge")
    return np.pad(a, pad, mode="constant", constant_values=fill)


def _blocks(a: np.ndarray) -> np.ndarray:
    """(nx/2, ny/2, nz/2, 8) view-or-copy of the 2×2×2 blocks of an even-shaped array (a
    slab: a non-contiguous one is copied, the slab only)."""
    nx, ny, nz = a.shape
    b = np.ascontiguousarray(a).reshape(nx // 2, 2, ny // 2, 2, nz // 2, 2)
    return b.transpose(0, 2, 4, 1, 3, 5).reshape(nx // 2, ny // 2, nz // 2, 8)


#: planes (of the slowest axis) per slab when a big array is halved slab by slab
SLAB_PLANES = 32


def _by_slabs(a: np.ndarray, halve, dtype, progress=None) -> np.ndarray:
    """Apply ``halve`` (2×2×2 reduction of an array) slab by slab along axis 0.

    Slabs are an even number of planes thick, so every block lies in one slab and the result
    is the same as one call; only a slab's worth of scratch exists at a time, and the pages of
    a memory-mapped source are released after each slab.  ``progress(voxels)``, if given, is
    called after each slab with the source voxels it covered (it may raise to stop).
    """
    from tagcast.model.volume import release_pages

    out = np.empty(level_shape(a.shape, 1), dtype)
    for s in range(0, a.shape[0], SLAB_PLANES):
        slab = a[s:s + SLAB_PLANES]
        out[s // 2:(s + SLAB_PLANES + 1) // 2] = halve(slab)
        release_pages(a)
        if progress is not None:
            progress(slab.size)
    return out


def _mean_block(a: np.ndarray) -> np.ndarray:
    m = _blocks(_pad_even(a)).astype(np.float32).mean(axis=-1)
    if a.dtype.kind in "iu":
        info = np.iinfo(a.dtype)
        return np.clip(np.rint(m), info.min, info.max).astype(a.dtype)
    return m.astype(a.dtype)


def downsample_mean(data: np.ndarray, *, progress=None) -> np.ndarray:
    """Halve every axis by averaging 2×2×2 blocks; integer data is rounded back to its dtype.

    ``progress(voxels)``: called after each slab with the voxels of ``data`` it covered."""
    a = np.asarray(data)
    if a.ndim != 3:
        raise TagcastError(f"the pyramid needs 3D data, got shape {a.shape}")
    view, perm = memory_order(a)
    if perm != (0, 1, 2):  # axes are alike: work on the view whose slabs are contiguous, no copy
        return downsample_mean(view, progress=progress).transpose(tuple(np.argsort(perm)))
    return _by_slabs(a, _mean_block, a.dtype, progress)


def label_priority(counts: np.ndarray) -> np.ndarray:
    """Priority per compact ID from its voxel count: rarer objects rank higher, ID 0 lowest.

    Returns ``rank`` (uint16/uint32, ``rank[0] == 0``, all other ranks distinct and ≥ 1).
    Ties are broken by the smaller ID, so the result does not depend on anything but counts.
    """
    counts = np.asarray(counts, np.int64)
    n = len(counts)
    order = np.lexsort((np.arange(1, n), -counts[1:]))  # most voxels first → lowest rank
    rank = np.zeros(n, np.uint32)
    rank[1 + order] = np.arange(1, n, dtype=np.uint32)
    return rank.astype(np.uint16) if n <= 65536 else rank


def downsample_labels(ids: np.ndarray, rank: np.ndarray, *, progress=None) -> np.ndarray:
    """Halve every axis of compact IDs: each 2×2×2 block keeps its highest-``rank`` ID.

    The result holds only IDs present in the corresponding block (never an invented or an
    averaged ID), in the dtype of ``ids``.  ``progress``: as for :func:`downsample_mean`.
    """
    a = np.asarray(ids)
    if a.ndim != 3:
        raise TagcastError(f"the pyramid needs 3D labels, got shape {a.shape}")
    view, perm = memory_order(a)
    if perm != (0, 1, 2):  # as in downsample_mean (a flipped axis keeps its own index: no copy)
        return downsample_labels(view, rank, progress=progress).transpose(tuple(np.argsort(perm)))
    rank = np.asarray(rank)
    inverse = np.zeros(int(rank.max()) + 1, a.dtype)
    inverse[rank] = np.arange(len(rank), dtype=a.dtype)

    def halve(slab):
        if slab.dtype in (np.uint8, np.uint16):
            from tagcast.model._pyramid_kernels import halve_labels

            out = np.empty(level_shape(slab.shape, 1), a.dtype)
            halve_labels(slab, rank, inverse, out)   # one pass, no slab-sized scratch arrays
            return out
        return _halve_labels_numpy(slab, rank, inverse)

    return _by_slabs(a, halve, a.dtype, progress)


def _halve_labels_numpy(slab: np.ndarray, rank: np.ndarray, inverse: np.ndarray) -> np.ndarray:
    """The rule of :func:`downsample_labels` on one slab in numpy (the reference of the
    compiled :func:`tagcast.model._pyramid_kernels.halve_labels`; used for other dtypes)."""
    r = np.take(rank, _pad_even(slab, fill=0))
    return inverse[_blocks(r).max(axis=-1)]


def downsample_levels(data: np.ndarray, n_levels: int, *, labels: bool = False, rank=None):
    """Levels 1 … ``n_levels`` − 1 of ``data`` (level 0 is ``data``), each from the previous."""
    out = [data]
    for _ in range(1, int(n_levels)):
        prev = out[-1]
        out.append(downsample_labels(prev, rank) if labels else downsample_mean(prev))
    return out


# ---- the finest level that fits a budget ---------------------------------------------------------
def texture_bytes(shape, *, ids_dtype=None, normals: bool = False) -> int:
    """GPU bytes of one level's textures: R16 intensity, R8UI/R16UI IDs, RG8 normals (2 bytes,
    octahedral).

    (The per-ID tables and the brick texture are a few MB at most and not counted.)
    """
    n = int(np.prod([int(v) for v in shape], dtype=np.int64))
    per = 2
    if ids_dtype is not None:
        per += np.dtype(ids_dtype).itemsize
        if normals:
            per += 2
    return n * per


def fit_level(shape, budget_bytes: int, *, ids_dtype=None, normals: bool = False,
              max_3d: int = 2048, max_level: int = 12) -> int:
    """The finest level whose textures fit ``budget_bytes`` and whose axes fit ``max_3d``.

    Raises TagcastError when even ``max_level`` does not fit (a budget of a few kB).
    """
    for level in range(max_level + 1):
        lshape = level_shape(shape, level)
        if max(lshape) <= max_3d and texture_bytes(lshape, ids_dtype=ids_dtype,
                                                    normals=normals) <= budget_bytes:
            return level
    raise TagcastError(f"no resolution level of a {'×'.join(map(str, shape))} volume fits a GPU "
                       f"budget of {budget_bytes / 2**20:.1f} MB; raise --gpu-budget")


def _digest(arr) -> str:
    import hashlib

    return hashlib.sha1(np.ascontiguousarray(arr).tobytes()).hexdigest()[:16]


def intensity_cache_key(cache, volume):
    """The pyramid cache key of ``volume``'s intensity levels (None: not from a file)."""
    data = volume.data
    return cache.key(volume.path, kind="intensity", shape=list(data.shape), dtype=str(data.dtype),
                     affine=_digest(np.asarray(volume.affine, float)))


def labels_cache_key(cache, labels):
    """The pyramid cache key of ``labels``' levels: the file plus what loading made of it (its
    grid, dtype, affine and compact-ID → value table)."""
    ids = labels.ids
    return cache.key(labels.path, kind="labels", shape=list(ids.shape), dtype=str(ids.dtype),
                     affine=_digest(np.asarray(labels.affine, float)), values=_digest(labels.values))


class CacheSlot:
    """Where a level's labels live in a pyramid cache: ``cache``, entry ``key``, ``level``, and
    the very array (``ids``) read or built there — data derived from that level (its brick
    occupancy, :mod:`tagcast.renderer.occupancy_cache`) is stored beside it."""

    def __init__(self, cache, key: str, level: int, ids):
        self.cache, self.key, self.level, self.ids = cache, key, int(level), ids

    def __repr__(self) -> str:
        return f"CacheSlot(level={self.level}, key={self.key[:8]}…)"


class BuildProgress:
    """Reports the building of a level to the :mod:`tagcast.progress` hook, if one is set:
    ``hook(path, voxels halved so far, voxels to halve)`` under the stage ``building level L
    of``, from 0 to the total.  The hook may raise :class:`~tagcast.progress.Cancelled`
    (the viewer's Cancel): the build stops between two slabs."""

    def __init__(self, path, level: int, total: int):
        from tagcast.progress import current_hook

        self.hook = current_hook()
        self.path = str(path) if path else "the volume"
        self.what = f"building level {int(level)} of"
        self.total, self.done = max(int(total), 1), 0

    def _report(self) -> None:
        from tagcast.progress import stage

        with stage(self.what):
            self.hook(self.path, min(self.done, self.total), self.total)

    def start(self) -> None:
        if self.hook is not None:
            self._report()

    def __call__(self, voxels: int) -> None:
        self.done += int(voxels)
        if self.hook is not None:
            self._report()


def cached_level(data: np.ndarray, level: int, halve, *, cache=None, key=None,
                 writable: bool = False, path=None) -> np.ndarray:
    """``data`` at pyramid ``level``: each level from the one before (``halve(arr, progress=)``),
    read from ``cache`` (a :class:`~tagcast.io.pyramid_cache.PyramidCache`) where an entry
    ``key`` holds it (``writable``: mapped copy-on-write, else read-only), and stored there when
    built.  Level 0 is ``data`` itself.

    Levels built here report to the progress hook (:mod:`tagcast.progress`), as ``building
    level L of`` ``path``, slab by slab, monotone to 100 %.  A Cancel raised by the hook stops
    between slabs: the level being built is dropped unstored (each stored level is a whole file,
    written atomically), finer levels already stored stay cached."""
    start, arr = 0, data
    if cache is not None and key is not None:
        for lv in range(int(level), 0, -1):  # the finest cached level at or below the target
            got = cache.load(key, lv, shape=level_shape(data.shape, lv), dtype=data.dtype,
                             writable=writable)
            if got is not None:
                start, arr = lv, got
                break
    if start >= int(level):
        return arr
    todo = sum(int(np.prod(level_shape(data.shape, lv), dtype=np.int64)) for lv in range(start, int(level)))
    progress = BuildProgress(path, level, todo)
    progress.start()
    for lv in range(start + 1, int(level) + 1):
        arr = halve(arr, progress=progress)
        if cache is not None and key is not None:
            cache.store(key, lv, arr, describe={"level0_shape": list(data.shape), "dtype": str(data.dtype)})
    return arr


def volume_at_level(volume, labels, level: int, *, cache=None, writable: bool = False):
    """``(volume, labels)`` at pyramid ``level`` (level 0: the same objects, untouched).

    With ``cache`` (a :class:`~tagcast.io.pyramid_cache.PyramidCache`) levels of data read from
    a file are taken from it when there and stored when built, so the next call maps them from
    disk instead of downsampling the whole file again.  The cache keys by the file: data
    changed in memory since loading (an edit) must not be passed with a cache.  Cached levels
    are read-only maps, and the labels carry a :class:`CacheSlot` (their brick occupancy is
    cached too); with ``writable`` (the viewer, whose labels are edited) they are copy-on-write
    maps — edits stay in memory — and carry no slot.
    """
    if level == 0:
        return volume, labels
    from dataclasses import replace

    vkey = intensity_cache_key(cache, volume) if cache is not None else None
    data = cached_level(volume.data, level, downsample_mean, cache=cache, key=vkey, writable=writable,
                        path=volume.path)
    affine = level_affine(volume.affine, level)
    spacing = tuple(float(v) for v in np.sqrt((affine[:3, :3] ** 2).sum(axis=0)))
    meta = dict(volume.metadata, pyramid_level=level)
    coarse_vol = replace(volume, data=data, spacing=spacing, affine=affine, metadata=meta)
    coarse_vol.forget_value_range()
    coarse_lab = None
    if labels is not None:
        rank = []   # from the full-resolution counts, only when a level must be built

        def halve(ids, *, progress=None):
            if not rank:
                rank.append(label_priority(labels.counts()))
            return downsample_labels(ids, rank[0], progress=progress)

        lkey = labels_cache_key(cache, labels) if cache is not None else None
        ids = cached_level(labels.ids, level, halve, cache=cache, key=lkey, writable=writable,
                           path=labels.path)
        meta = dict(labels.metadata, pyramid_level=level)
        if lkey is not None and not writable:
            meta["pyramid_cache"] = CacheSlot(cache, lkey, level, ids)
        coarse_lab = replace(labels, ids=ids, affine=affine, spacing=spacing, metadata=meta)
    return coarse_vol, coarse_lab


def fit_to_budget(volume, labels, *, budget_bytes: int, normals: bool, max_3d: int = 2048, cache=None,
                  writable: bool = False):
    """``(volume, labels, info)``: the finest level of the pair that fits the GPU budget.

    ``info`` (JSON-ready): ``level`` (counted from the data given; a level already read from an
    OME-Zarr pyramid adds its own, see ``metadata["zarr_level"]``), ``level_shape``,
    ``full_shape``, ``gpu_budget_mb``, ``texture_mb`` (what the chosen level's textures take)
    and ``full_texture_mb``.  Level 0 returns the very same objects (pixel-identical path).
    ``cache``, ``writable``: see :func:`volume_at_level`.
    """
    ids_dtype = None if labels is None else labels.ids.dtype
    shape = tuple(int(v) for v in volume.data.shape)
    level = fit_level(shape, budget_bytes, ids_dtype=ids_dtype, normals=normals, max_3d=max_3d)
    stored = int(volume.metadata.get("zarr_level", 0) or 0)
    full = shape
    if stored:
        full = tuple(volume.metadata.get("zarr_levels", [shape])[0])
    out_vol, out_lab = volume_at_level(volume, labels, level, cache=cache, writable=writable)
    lshape = tuple(int(v) for v in out_vol.data.shape)
    info = {"level": stored + level, "level_shape": list(lshape), "full_shape": list(full),
            "gpu_budget_mb": round(budget_bytes / 2 ** 20, 1),
            "texture_mb": round(texture_bytes(lshape, ids_dtype=ids_dtype, normals=normals) / 2 ** 20, 1),
            "full_texture_mb": round(texture_bytes(full, ids_dtype=ids_dtype, normals=normals) / 2 ** 20, 1)}
    return out_vol, out_lab, info
