"""The slice overlay's (ID, grey) blend table gives exactly the float blend it replaces, with and
without outlines, for few and many IDs and for non-contiguous slice views."""

from __future__ import annotations

import numpy as np
import pytest

from tagcast.model import slices


@pytest.mark.parametrize("n_ids", [2, 5, 300, slices.BLEND_TABLE_IDS])
@pytest.mark.parametrize("outline", [False, True])
def test_the_blend_table_equals_the_float_blend(monkeypatch, n_ids, outline):
    rng = np.random.default_rng(n_ids)
    grey = rng.integers(0, 256, (40, 90, 3), dtype=np.uint8)[:, :, 1].T       # a strided view
    ids = rng.integers(0, n_ids, (90, 40)).astype(np.uint8 if n_ids <= 256 else np.uint16)
    ids[:30] = 0
    ids[40:60, 10:30] = 1                                                   # a block: outlines
    table = rng.random((n_ids, 4)).astype(np.float32)
    if n_ids > 2:
        table[-1, 3] = 0.0                                                  # a hidden object
    fast = slices.overlay(grey, ids, table, alpha=0.45, outline=outline)
    monkeypatch.setattr(slices, "BLEND_TABLE_IDS", 0)                       # the float path
    slow = slices.overlay(grey, ids, table, alpha=0.45, outline=outline)
    assert fast.dtype == slow.dtype == np.uint8
    assert np.array_equal(fast, slow)
    assert not np.array_equal(fast[..., :3], np.repeat(grey[..., None], 3, axis=2))   # it drew
