"""Multi-resolution levels of a volume and its labels (pure numpy, no GL).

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
    """(nx/2, ny/2, nz/2, 8) view-or-copy of the 2×2×2 blocks of an even-shaped array."""
    nx, ny, nz = a.shape
    b = np.ascontiguousarray(a).reshape(nx // 2, 2, ny // 2, 2, nz // 2, 2)
    return b.transpose(0, 2, 4, 1, 3, 5).reshape(nx // 2, ny // 2, nz // 2, 8)


def downsample_mean(data: np.ndarray) -> np.ndarray:
    """Halve every axis by averaging 2×2×2 blocks; integer data is rounded back to its dtype."""
    a = np.asarray(data)
    if a.ndim != 3:
        raise TagcastError(f"the pyramid needs 3D data, got shape {a.shape}")
    if a.flags.f_contiguous and not a.flags.c_contiguous:  # axes are alike: work on the transpose
        return downsample_mean(a.T).T
    m = _blocks(_pad_even(a)).astype(np.float32).mean(axis=-1)
    if a.dtype.kind in "iu":
        info = np.iinfo(a.dtype)
        return np.clip(np.rint(m), info.min, info.max).astype(a.dtype)
    return m.astype(a.dtype)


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


def downsample_labels(ids: np.ndarray, rank: np.ndarray) -> np.ndarray:
    """Halve every axis of compact IDs: each 2×2×2 block keeps its highest-``rank`` ID.

    The result holds only IDs present in the corresponding block (never an invented or an
    averaged ID), in the dtype of ``ids``.
    """
    a = np.asarray(ids)
    if a.ndim != 3:
        raise TagcastError(f"the pyramid needs 3D labels, got shape {a.shape}")
    if a.flags.f_contiguous and not a.flags.c_contiguous:
        return downsample_labels(a.T, rank).T
    rank = np.asarray(rank)
    inverse = np.zeros(int(rank.max()) + 1, a.dtype)
    inverse[rank] = np.arange(len(rank), dtype=a.dtype)
    r = np.take(rank, _pad_even(a, fill=0))
    return inverse[_blocks(r).max(axis=-1)]


def downsample_levels(data: np.ndarray, n_levels: int, *, labels: bool = False, rank=None):
    """Levels 1 … ``n_levels`` − 1 of ``data`` (level 0 is ``data``), each from the previous."""
    out = [data]
    for _ in range(1, int(n_levels)):
        prev = out[-1]
        out.append(downsample_labels(prev, rank) if labels else downsample_mean(prev))
    return out
