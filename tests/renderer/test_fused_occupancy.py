"""The skip-cell scan also collects the brick occupancy (one pass over the labels, issue 19
item 4): the same cells, keys and brick pairs as the separate passes, in every memory layout."""

from __future__ import annotations

import numpy as np
import pytest

from tagcast.model import layout
from tagcast.renderer.bricks import BrickOccupancy
from tagcast.renderer.skip_cells import MASK_IDS, SkipCells


def _labels(shape, seed, n_ids):
    """Blocky labels (runs of one ID, boundaries everywhere) with every ID < n_ids present."""
    rng = np.random.default_rng(seed)
    coarse = rng.integers(0, n_ids, size=tuple(-(-n // 3) for n in shape)).astype(np.uint8)
    ids = np.repeat(np.repeat(np.repeat(coarse, 3, 0), 3, 1), 3, 2)[:shape[0], :shape[1], :shape[2]]
    ids = ids.copy()
    lone = rng.random(shape) < 0.02                  # lone voxels of any ID: several-ID cells,
    ids[lone] = rng.integers(0, n_ids, size=int(lone.sum()))    # and IDs only a brick's rim holds
    return ids


def _layouts(ids, tmp_path):
    """The same voxels as C, Fortran, flipped and permuted views, and a flipped file map."""
    f = np.asfortranarray(ids[::-1, :, ::-1])[::-1, :, ::-1]
    p = np.ascontiguousarray(ids.transpose(1, 2, 0)).transpose(2, 0, 1)
    path = tmp_path / "ids.raw"
    np.asfortranarray(ids[:, ::-1])[...].T.tofile(path)   # x fastest on disk, y stored reversed
    mm = np.memmap(path, np.uint8, "r", shape=ids.shape, order="F")[:, ::-1]
    yield "C", ids
    yield "F", f
    yield "permuted", p
    yield "mapped, flipped", mm


@pytest.mark.parametrize("shape,cell,brick,n_ids", [((37, 29, 23), 8, 16, 5), ((40, 18, 33), 2, 16, 9),
                                                     ((21, 34, 17), 4, 8, 3), ((19, 17, 20), 1, 4, 64)])
def test_fused_scan_equals_the_separate_passes(tmp_path, monkeypatch, shape, cell, brick, n_ids):
    monkeypatch.setattr(layout, "SLAB_VOXELS", 700)     # many slabs: their seams are checked too
    ids = _labels(shape, 7, n_ids)
    want_occ = BrickOccupancy(ids, brick, n_ids=n_ids)
    want_cells = SkipCells(ids, cell, n_ids=MASK_IDS + 1)    # the sorted-insertion path
    for name, arr in _layouts(ids, tmp_path):
        assert np.array_equal(arr, ids), name
        sc = SkipCells(arr, cell, n_ids=n_ids, brick=brick)
        assert np.array_equal(sc.single, want_cells.single), name
        assert np.array_equal(sc.keys, want_cells.keys), name
        occ = sc.brick_occupancy(brick)
        assert occ is not None, name
        assert np.array_equal(occ.bricks, want_occ.bricks), name
        assert np.array_equal(occ.ids, want_occ.ids), name
        assert np.array_equal(occ.uniform_bricks(), want_occ.uniform_bricks()), name


def test_no_fused_pairs_where_they_cannot_be_exact():
    ids = _labels((20, 20, 20), 3, 4)
    assert SkipCells(ids, 8, n_ids=4, brick=12).brick_occupancy(12) is None     # cells do not tile
    assert SkipCells(ids, 2, n_ids=MASK_IDS + 1, brick=16).brick_occupancy(16) is None   # many IDs
    sc = SkipCells(ids, 2, n_ids=4, brick=16)
    assert sc.brick_occupancy(8) is None                     # another brick size
    ids[3:5, 3:5, 3:5] = 2
    sc.update(ids, (slice(3, 5),) * 3)
    assert sc.brick_occupancy(16) is None                    # an edit: the pairs are stale
