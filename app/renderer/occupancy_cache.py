"""Brick occupancy of a pyramid level, kept in the pyramid cache beside the level itself.

:func:`tagcast.model.pyramid.volume_at_level` marks the labels of a level it read or built
through a :class:`~tagcast.io.pyramid_cache.PyramidCache` (``metadata["pyramid_cache"]``, a
:class:`~tagcast.model.pyramid.CacheSlot`).  For such labels :func:`brick_occupancy` reads the
per-brick ID sets from that entry (``level<L>.occupancy<B>.npz``) instead of walking the level,
and stores them there the first time.  Any other labels (in memory, edited, not from a cache)
get a freshly built :class:`~tagcast.renderer.bricks.BrickOccupancy`, as before.

:func:`occupancy_and_cells` gives the renderer both of its label tables, the occupancy and the
skip cells, from one pass over the labels where it can (the skip-cell scan collects the brick
sets as it goes: :class:`~tagcast.renderer.skip_cells.SkipCells` with ``brick``).
"""

from __future__ import annotations

import numpy as np

from tagcast.renderer.bricks import BrickOccupancy


def _slot(labels, ids):
    """The pyramid-cache slot of ``labels`` when ``ids`` are its cached level, else None."""
    slot = labels.metadata.get("pyramid_cache") if isinstance(labels.metadata, dict) else None
    if slot is None or labels.ids is not slot.ids or tuple(ids.shape) != tuple(slot.ids.shape):
        return None
    return slot


def _meta(ids, brick: int, n_ids: int) -> np.ndarray:
    return np.array([*ids.shape, int(brick), int(n_ids)], np.int64)


def _load(slot, labels, ids, brick: int) -> BrickOccupancy | None:
    """The occupancy stored beside the cached level, or None (missing or not matching)."""
    got = slot.cache.load_arrays(slot.key, slot.level, f"occupancy{int(brick)}")
    if got is None:
        return None
    try:
        if got["meta"].astype(np.int64).tolist() == _meta(ids, brick, labels.n_ids).tolist():
            return BrickOccupancy.from_pairs(ids.shape, brick, labels.n_ids, got["bricks"], got["ids"])
    except (KeyError, ValueError):
        pass
    slot.cache.warn(f"pyramid cache: the brick occupancy of level {slot.level} does not match "
                    "its labels; built again")
    return None


def _store(slot, labels, ids, brick: int, occ: BrickOccupancy) -> None:
    slot.cache.store_arrays(slot.key, slot.level, f"occupancy{int(brick)}", {
        "meta": _meta(ids, brick, labels.n_ids), "bricks": occ.bricks, "ids": occ.ids})


def brick_occupancy(labels, ids: np.ndarray, brick: int) -> BrickOccupancy:
    """The :class:`BrickOccupancy` of ``ids`` (``labels.ids``): from the pyramid cache when the
    labels are a cached level, else built (and stored when they are a level built just now)."""
    slot = _slot(labels, ids)
    occ = None if slot is None else _load(slot, labels, ids, brick)
    if occ is None:
        occ = BrickOccupancy(ids, brick, n_ids=labels.n_ids)
        if slot is not None:
            _store(slot, labels, ids, brick, occ)
    return occ


def occupancy_and_cells(labels, ids: np.ndarray, brick: int, cell: int):
    """``(BrickOccupancy, SkipCells)`` of ``ids`` (``labels.ids``) for ``brick``-voxel bricks
    and ``cell``-voxel skip cells: the occupancy from the pyramid cache as :func:`brick_occupancy`
    when it is there, else collected by the skip-cell scan in the same pass over the labels
    (one read of a memory-mapped file instead of two: on the 1 GB LAS-C labels 1.1 CPU s
    instead of 2.7), or built apart where the scan cannot (the cells do not tile the bricks,
    64 IDs or more)."""
    from tagcast.renderer.skip_cells import SkipCells

    slot = _slot(labels, ids)
    occ = None if slot is None else _load(slot, labels, ids, brick)
    if occ is not None:
        return occ, SkipCells(ids, cell, n_ids=labels.n_ids)
    cells = SkipCells(ids, cell, n_ids=labels.n_ids, brick=brick)
    occ = cells.brick_occupancy(brick)
    if occ is None:
        occ = BrickOccupancy(ids, brick, n_ids=labels.n_ids)
    if slot is not None:
        _store(slot, labels, ids, brick, occ)
    return occ, cells
