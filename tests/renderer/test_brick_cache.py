"""The brick cache's CPU model: level choice from the camera, LRU slots, the page table."""

import numpy as np
import pytest

from tagcast.errors import TagcastError
from tagcast.model.camera import OrbitCamera
from tagcast.model.pyramid import downsample_levels
from tagcast.renderer.brick_cache import (APRON, BrickCache, BrickGrid, PageTable, ViewGeometry,
                                          atlas_layout, brick_block, occupancy_levels, slot_bytes,
                                          wanted_bricks, wanted_level)

SHAPE = (2048, 2048, 2048)     # a 4 GB-class volume: the walk only opens what it needs
GRID = BrickGrid(SHAPE, 32, 6)
AFFINE = np.eye(4)


def _camera(zoom=1.0):
    cam = OrbitCamera.framing(AFFINE, SHAPE)
    cam.zoom = zoom
    return cam


def _levels(zoom, viewport=(512, 512), **kw):
    view = ViewGeometry.of(_camera(zoom), viewport)
    return wanted_bricks(GRID, AFFINE, view, **kw), view


def test_the_wanted_bricks_tile_the_visible_volume_once():
    for zoom in (1.0, 4.0):
        keys, _ = _levels(zoom, viewport=(128, 128))
        cover = np.zeros(GRID.grid(0), np.int32)
        for level, i, j, k in keys:
            s = 1 << level
            cover[i * s:(i + 1) * s, j * s:(j + 1) * s, k * s:(k + 1) * s] += 1
        assert cover.max() == 1                        # never twice
        if zoom == 1.0:
            assert (cover == 1).all()                  # framed: the whole volume is in view


def test_zooming_in_asks_for_finer_levels_near_the_view_centre():
    far, _ = _levels(1.0, viewport=(128, 128))
    near, _ = _levels(8.0, viewport=(128, 128))
    assert min(k[0] for k in near) < min(k[0] for k in far)
    assert min(k[0] for k in near) == 0
    # the finest bricks are the ones nearest the eye; far bricks stay coarser
    assert near[0][0] == 0
    assert near[-1][0] > 0
    # framed, the 2048³ volume in 128 px needs no level finer than 4; in 512 px level 2
    assert min(k[0] for k in far) == 4
    assert min(k[0] for k in _levels(1.0)[0]) == 2


def test_the_list_is_nearest_first():
    keys, view = _levels(6.0, viewport=(128, 128))
    d = []
    for level, *idx in keys:
        lo, hi = GRID.voxel_box(level, np.array([idx]))
        box_lo, box_hi = lo[0] - 0.5, hi[0] - 0.5
        d.append(np.linalg.norm(np.maximum(np.maximum(box_lo - view.eye, view.eye - box_hi), 0)))
    assert d == sorted(d)


def test_bricks_out_of_view_or_empty_are_not_asked_for():
    zoomed, _ = _levels(8.0)
    assert len({k for k in zoomed if k[0] == 0}) < GRID.count(0)
    occ = np.zeros(GRID.grid(0), bool)
    occ[:4, :4, :4] = True                             # one corner holds the only object
    keys, _ = _levels(1.0, occupied=occupancy_levels(occ, GRID.n_levels))
    for level, i, j, k in keys:
        s = 1 << level
        assert occ[i * s:(i + 1) * s, j * s:(j + 1) * s, k * s:(k + 1) * s].any()
    clipped, _ = _levels(1.0, clip_box=((0, 0, 0), (512, 2048, 2048)))
    assert all(GRID.voxel_box(k[0], np.array([k[1:]]))[0][0, 0] < 512 for k in clipped)


def test_wanted_level_follows_the_voxel_footprint():
    assert wanted_level([4.0, 1.0, 0.5, 0.26, 0.01], 5).tolist() == [0, 0, 1, 1, 4]


def test_lru_keeps_pinned_and_wanted_bricks_and_evicts_the_oldest():
    cache = BrickCache(3)
    cache.insert((2, 0, 0, 0), pin=True)
    cache.insert((0, 0, 0, 0))
    cache.insert((0, 1, 0, 0))
    cache.touch((0, 0, 0, 0))                          # (0, 1, 0, 0) is now the oldest
    slot, evicted = cache.insert((0, 2, 0, 0))
    assert evicted == (0, 1, 0, 0) and cache.evictions == 1
    plan = cache.plan([(0, 2, 0, 0), (0, 3, 0, 0), (0, 0, 0, 0)])
    # both other slots are pinned or wanted this frame: nothing can be loaded now
    assert plan.loads == [] and plan.pending == 1 and plan.finest == 0
    plan = cache.plan([(0, 3, 0, 0)])
    assert plan.loads == [(0, 3, 0, 0)]
    cache.insert((0, 3, 0, 0))
    assert (2, 0, 0, 0) in cache and len(cache) == 3
    with pytest.raises(TagcastError):
        BrickCache(0)


def test_slots_and_atlas_layout_keep_to_the_budget():
    per = slot_bytes(32, ids_bytes=1, normals=True)
    assert per == 34 ** 3 * 5
    for budget in (per * 7, per * 100, 512 << 20):
        n = budget // per
        sx, sy, sz = atlas_layout(n, 34)
        assert 1 <= sx * sy * sz <= n and max(sx, sy, sz) * 34 <= 2048
        assert sx * sy * sz >= n // 2                  # most of the budget is used
    with pytest.raises(TagcastError):
        atlas_layout(0, 34)


def test_the_page_table_falls_back_to_the_finest_resident_level():
    grid = BrickGrid((64, 64, 64), 16, 3)              # level grids 4³, 2³, 1³
    table = PageTable(grid, (2, 2, 2))
    assert (table.level_map() == 3).all()              # nothing resident
    table.set((2, 0, 0, 0), 0)
    assert (table.level_map() == 2).all()
    table.set((0, 1, 2, 3), 5)
    lv = table.level_map()
    assert lv[1, 2, 3] == 0 and (lv == 0).sum() == 1
    ent = table.entries[1, 2, 3]
    assert ent[:3].tolist() == (table.slot_origin(5) + APRON - np.array([1, 2, 3]) * 16).tolist()
    table.set((1, 0, 1, 1), 1)
    assert table.level_map()[0, 2, 2] == 1 and table.level_map()[1, 2, 3] == 0
    table.set((0, 1, 2, 3), None)                      # evicted: the level-1 brick covers it
    assert table.level_map()[1, 2, 3] == 1
    assert table.take_dirty() and table.take_dirty() == []


def test_a_brick_block_repeats_the_edges_and_matches_the_level():
    data = np.arange(40 * 24 * 20, dtype=np.int32).reshape(40, 24, 20)
    grid = BrickGrid(data.shape, 16, 1)
    block = brick_block(data, grid, (0, 2, 1, 1))     # the last, partial brick on every axis
    assert block.shape == (18, 18, 18)
    assert np.array_equal(block[1:9, 1:9, 1:5], data[32:40, 16:24, 16:20])
    assert np.array_equal(block[0, 1:9, 1:5], data[31, 16:24, 16:20])
    assert np.array_equal(block[-1, 1:9, 1:5], data[39, 16:24, 16:20])   # clamp to edge


def test_level_voxels_nest_with_the_page_arithmetic():
    # level-L voxel of level-0 voxel c is c >> L (ceil-halving pyramid, 2×2×2 blocks)
    data = np.random.default_rng(1).random((33, 20, 17)).astype(np.float32)
    lv = list(downsample_levels(data, 3))          # levels 0, 1, 2
    for L in range(3):
        assert lv[L].shape == BrickGrid(data.shape, 16, 3).level_shape(L)
        assert tuple(int(v) for v in (np.array([32, 19, 16]) >> L)) < lv[L].shape
    assert np.isclose(lv[1][16, 9, 8], data[32:34, 18:20, 16:18].mean())


def test_a_bounded_list_refines_the_nearest_bricks_first():
    full, _ = _levels(8.0, viewport=(128, 128))
    bounded, view = _levels(8.0, viewport=(128, 128), max_bricks=300)
    assert len(bounded) <= 300 < len(full)
    assert bounded[0][0] == 0                          # the nearest still get level 0
    assert max(k[0] for k in bounded) > max(k[0] for k in full) or len(bounded) < len(full)


def test_more_wanted_bricks_than_slots_loads_what_fits_and_never_raises():
    cache = BrickCache(4)
    cache.insert((1, 0, 0, 0), pin=True)               # the coarsest level: the fallback
    wanted = [(0, i, 0, 0) for i in range(6)]          # six bricks wanted, three slots left
    plan = cache.plan(wanted)
    assert plan.loads == wanted[:3] and plan.pending == 6 and plan.room == 0 and plan.limited
    for key in plan.loads:                             # every planned load finds a slot
        cache.insert(key)
    assert cache.evictions == 0 and len(cache) == 4
    plan = cache.plan(wanted)
    # the budget is full of pinned and wanted bricks: nothing more is planned, nothing evicted
    assert plan.loads == [] and plan.pending == 3 and plan.limited and cache.room() == 0
    assert all(k in cache for k in wanted[:3]) and (1, 0, 0, 0) in cache
    # the view moves on: the bricks no longer wanted make room, the fallback stays
    plan = cache.plan(wanted[3:])
    assert plan.loads == wanted[3:] and not plan.limited
    for key in plan.loads:
        cache.insert(key)
    assert cache.evictions == 3 and (1, 0, 0, 0) in cache
    with pytest.raises(TagcastError):                  # inserting past the plan is a caller bug
        cache.insert((0, 9, 0, 0))
