"""Brick occupancy of a pyramid level, kept in the pyramid cache beside the level itself.

:func:`tagcast.model.pyramid.volume_at_level` marks the labels of a level it read or built
through a :class:`~tagcast.io.pyramid_cache.PyramidCache` (``metadata["pyramid_cache"]``, a
:class:`~tagcast.model.pyramid.CacheSlot`).  For such labels :func:`brick_occupancy` reads the
per-brick ID sets from that entry (``level<L>.occupancy<B>.npz``) instead of walking the level,
and stores them there the first time.  Any other labels (in memory, edited, not from a cache)
get a freshly built :class:`~tagcast.renderer.bricks.BrickOccupancy`, as before.
"""

from __future__ import annotations

import numpy as np

from tagcast.renderer.bricks import BrickOccupancy


def brick_occupancy(labels, ids: np.ndarray, brick: int) -> BrickOccupancy:
    """The :class:`BrickOccupancy` of ``ids`` (``labels.ids``): from the pyramid cache when the
    labels are a cached level, else built (and stored when they are a level built just now)."""
    slot = labels.metadata.get("pyramid_cache") if isinstance(labels.metadata, dict) else None
    if slot is None or labels.ids is not slot.ids or tuple(ids.shape) != tuple(slot.ids.shape):
        return BrickOccupancy(ids, brick, n_ids=labels.n_ids)
    name = f"occupancy{int(brick)}"
    got = slot.cache.load_arrays(slot.key, slot.level, name)
    if got is not None:
        try:
            meta = got["meta"].astype(np.int64).tolist()
            if meta == [*ids.shape, int(brick), int(labels.n_ids)]:
                return BrickOccupancy.from_pairs(ids.shape, brick, labels.n_ids, got["bricks"], got["ids"])
        except (KeyError, ValueError):
            pass
        slot.cache.warn(f"pyramid cache: the brick occupancy of level {slot.level} does not match "
                        "its labels; built again")
    occ = BrickOccupancy(ids, brick, n_ids=labels.n_ids)
    slot.cache.store_arrays(slot.key, slot.level, name, {
        "meta": np.array([*ids.shape, int(brick), int(labels.n_ids)], np.int64),
        "bricks": occ.bricks, "ids": occ.ids})
    return occ
