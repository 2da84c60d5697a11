"""Brick occupancy: per-brick ID sets (dilated by one voxel) and per-brick visibility."""

import numpy as np
import pytest

from tagcast.renderer.bricks import BrickOccupancy, brick_grid


def brute_sets(ids, b):
    grid = brick_grid(ids.shape, b)
    out = {}
    for bx in range(grid[0]):
        for by in range(grid[1]):
            for bz in range(grid[2]):
                sl = tuple(slice(max(g * b - 1, 0), min((g + 1) * b + 1, n))
                           for g, n in zip((bx, by, bz), ids.shape))
                out[(bx, by, bz)] = set(np.unique(ids[sl]).tolist())
    return out


@pytest.mark.parametrize("shape,b", [((20, 17, 9), 4), ((16, 16, 16), 8), ((33, 5, 12), 16)])
def test_sets_equal_brute_force_dilated_sets(shape, b):
    rng = np.random.default_rng(3)
    ids = np.zeros(shape, np.uint8)
    for _ in range(12):  # sparse small blobs
        c = [rng.integers(0, n) for n in shape]
        ids[tuple(slice(max(v - 1, 0), v + 1) for v in c)] = rng.integers(1, 9)
    occ = BrickOccupancy(ids, brick=b)
    for key, want in brute_sets(ids, b).items():
        assert occ.brick_id_set(*key) == want, key


@pytest.mark.parametrize("sparse", [False, True])
def test_dense_and_sparse_paths_for_many_ids_match_brute_force(monkeypatch, sparse):
    import tagcast.renderer.bricks as bricks

    if sparse:  # the np.unique path used when n_bricks × n_ids is too big for a dense table
        monkeypatch.setattr(bricks, "_DENSE_LIMIT", 0)
    rng = np.random.default_rng(4)
    ids = rng.integers(0, 60000, (24, 24, 24)).astype(np.uint16)
    occ = BrickOccupancy(ids, brick=8, n_ids=65536)
    for key, want in brute_sets(ids, 8).items():
        assert occ.brick_id_set(*key) == want
    ids[3:9, 0:2, 20:24] = 7
    occ.update(ids, (slice(3, 9), slice(0, 2), slice(20, 24)))
    for key, want in brute_sets(ids, 8).items():
        assert occ.brick_id_set(*key) == want


def test_region_update_equals_recompute():
    rng = np.random.default_rng(5)
    ids = (rng.random((40, 30, 20)) < 0.01).astype(np.uint8) * 3
    occ = BrickOccupancy(ids, brick=8)
    ids[15:17, 7:9, 0:3] = 5     # touches brick faces 16 and 8: neighbours must update too
    ids[30:40, 0:5, 10:20] = 0   # an erase
    for region in [(slice(15, 17), slice(7, 9), slice(0, 3)), (slice(30, 40), slice(0, 5), slice(10, 20))]:
        occ.update(ids, region)
    fresh = BrickOccupancy(ids, brick=8)
    assert np.array_equal(occ.bricks, fresh.bricks) and np.array_equal(occ.ids, fresh.ids)


def test_visibility_follows_focus_and_ignores_anonymous():
    ids = np.zeros((32, 16, 16), np.uint8)
    ids[2:4, 2:4, 2:4] = 1
    ids[16, 8, 8] = 2        # first layer of brick 1 → also in brick 0's footprint
    occ = BrickOccupancy(ids, brick=16)
    assert occ.visibility(np.array([True, False, False])).ravel().tolist() == [0, 0]
    assert occ.visibility(np.array([False, True, False])).ravel().tolist() == [1, 0]
    assert occ.visibility(np.array([False, False, True])).ravel().tolist() == [1, 1]
    assert occ.visibility(np.array([False, True])).ravel().tolist() == [1, 0]  # short mask: rest hidden


def test_visibility_of_a_256_cube_reads_only_the_pairs():
    """A focus change costs the (brick, id) pairs, not a pass over the voxels: after the
    occupancy is built the labels can change (here: are wiped) and visibility still answers
    from the pairs — the same as a brute-force per-brick check of the original labels."""
    ids = np.zeros((256, 256, 256), np.uint8)
    ids[40:200, 50:210, 60:220] = np.arange(160, dtype=np.uint8)[None, None, :] % 20 + 1
    want_sets = {}
    occ = BrickOccupancy(ids)
    focus = np.zeros(21, bool)
    focus[::3] = True
    for b in ((0, 0, 0), (3, 4, 5), (8, 8, 8), (12, 12, 13), (15, 15, 15)):
        box = tuple(slice(max(v * 16 - 1, 0), (v + 1) * 16 + 1) for v in b)
        present = np.unique(ids[box])
        want_sets[b] = bool(focus[present[present != 0]].any())
    ids[:] = 0
    vis = occ.visibility(focus)
    assert vis.shape == (16, 16, 16) and 0 < vis.sum() < vis.size
    assert len(occ.bricks) < ids.size // 500             # a few pairs per brick, not voxels
    for b, want in want_sets.items():
        assert bool(vis[b]) == want, b


def test_codes_flag_visibility_focus_map_and_single_ids():
    # bricks along x: b0 = [0, 16), b1 = [16, 32), b2 = [32, 48); footprints 0..16, 15..32, 31..47
    ids = np.zeros((48, 16, 16), np.uint8)
    ids[17:31] = 3
    ids[31:48] = 4
    occ = BrickOccupancy(ids, brick=16)
    assert [occ.brick_id_set(b, 0, 0) for b in range(3)] == [{0}, {0, 3, 4}, {4}]
    c = occ.codes(np.array([False, True, True, True, True])).ravel()
    assert c[0] == 0                               # nothing visible: skipped
    assert c[1] == 1                               # visible, all in focus, several IDs
    assert c[2] == 1 | (4 << 2)                    # visible, single ID 4
    c = occ.codes(np.array([False, True, True, True, False])).ravel()
    assert c[1] == 1 | 2                           # 4 is out of focus here: the focus map is needed
    assert c[2] == 0


def test_intensity_ranges_cover_each_dilated_footprint_and_tf_visibility():
    from tagcast.renderer.bricks import intensity_ranges, transfer_visible

    rng = np.random.default_rng(8)
    data = rng.normal(0, 1, (20, 12, 9)).astype(np.float32)
    r = intensity_ranges(data, -4.0, 4.0, brick=8)
    for bx in range(3):
        for by in range(2):
            for bz in range(2):
                sl = tuple(slice(max(g * 8 - 1, 0), min((g + 1) * 8 + 1, n))
                           for g, n in zip((bx, by, bz), data.shape))
                block = (data[sl] + 4.0) / 8.0
                assert np.isclose(r[bx, by, bz, 0], block.min()) and np.isclose(r[bx, by, bz, 1], block.max())
    alpha = np.zeros(256)
    assert not transfer_visible(r, alpha).any()
    alpha[255] = 0.1  # only values at the very top: visible only where a brick reaches them
    vis = transfer_visible(r, alpha)
    assert vis.sum() == (r[..., 1] >= 254 / 255 - 1e-4).sum()
