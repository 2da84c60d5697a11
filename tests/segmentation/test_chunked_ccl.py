"""The chunked split's kernels (segmentation/chunked/_ccl.py) against scipy and brute force."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage as ndi

from tagcast.segmentation.chunked import _ccl


@pytest.mark.parametrize("connectivity", [26, 6])
def test_label_ids_gives_ndimage_components_of_every_id(connectivity):
    # random blocks of 3 IDs at random densities: the components are ndimage.label's of each
    # ID (a bijection), numbered in the raster order of their first voxels, with their
    # sizes, boxes, first voxels and IDs
    rng = np.random.default_rng(7)
    structure = ndi.generate_binary_structure(3, 3 if connectivity == 26 else 1)
    for _ in range(25):
        shape = tuple(int(v) for v in rng.integers(1, 13, 3))
        ids = ((rng.random(shape) < rng.random()) * rng.integers(1, 4, shape)).astype(np.uint8)
        local, cid, size, lo, hi, first = _ccl.label_ids(ids, connectivity)
        assert local.dtype == np.int32 and (local[ids == 0] == 0).all()
        for c in np.unique(ids[ids > 0]):
            comp, n = ndi.label(ids == c, structure)
            pairs = np.unique(np.stack([comp[ids == c], local[ids == c]], 1), axis=0)
            assert len(pairs) == n and len(np.unique(pairs[:, 1])) == n
        n = int(local.max())
        assert len(cid) == len(size) == len(first) == n
        flat = local.ravel()
        for k in range(1, n + 1):
            where = np.flatnonzero(flat == k)
            xyz = np.stack(np.unravel_index(where, shape), 1)
            assert first[k - 1] == where[0] and size[k - 1] == len(where)
            assert (lo[k - 1] == xyz.min(0)).all() and (hi[k - 1] == xyz.max(0) + 1).all()
            assert cid[k - 1] == ids.ravel()[where[0]]
        assert (np.diff(first) > 0).all()


def test_label_ids_joins_a_long_chain_through_corners_only():
    ids = np.zeros((20, 20, 20), np.uint8)
    for i in range(20):
        ids[i, i, 19 - i] = 5
    local, cid, size, *_ = _ccl.label_ids(ids, 26)
    assert local.max() == 1 and size.tolist() == [20] and cid.tolist() == [5]
    local6, *_ = _ccl.label_ids(ids, 6)
    assert local6.max() == 20


def test_plane_pairs_equal_brute_force():
    rng = np.random.default_rng(3)
    offsets = [(d1, d2) for d1 in (-1, 0, 1) for d2 in (-1, 0, 1)]
    for _ in range(20):
        n1, n2 = (int(v) for v in rng.integers(1, 15, 2))
        u = (rng.integers(0, 4, (n1, n2)) * (rng.random((n1, n2)) < 0.6)).astype(np.int32)
        v = (rng.integers(0, 4, (n1, n2)) * (rng.random((n1, n2)) < 0.6)).astype(np.int32)
        row = rng.integers(0, 3, n1).astype(np.int64) * 100
        col = rng.integers(0, 3, n2).astype(np.int64) * 1000
        want = set()
        for y in range(n1):
            for z in range(n2):
                for d1, d2 in offsets:
                    yy, zz = y + d1, z + d2
                    if 0 <= yy < n1 and 0 <= zz < n2 and u[y, z] and v[yy, zz]:
                        want.add((10_000 + row[y] + col[z] + u[y, z],
                                  20_000 + row[yy] + col[zz] + v[yy, zz]))
        got = _ccl.plane_pairs(u, v, 10_000, 20_000, row, col, offsets)
        assert sorted(map(tuple, got.tolist())) == sorted(want)
        got6 = _ccl.plane_pairs(u, v, 10_000, 20_000, row, col, [(0, 0)])
        assert {tuple(p) for p in got6.tolist()} == {
            (10_000 + row[y] + col[z] + u[y, z], 20_000 + row[y] + col[z] + v[y, z])
            for y in range(n1) for z in range(n2) if u[y, z] and v[y, z]}


def _pieces_by_necks_flood(lab, spacing, depth, min_voxels):
    """The neck cut as segmentation.necks runs it (per-voxel union–find arrays)."""
    from tagcast.segmentation import necks

    dist = np.empty(lab.shape, np.float32)
    necks._chamfer(lab, np.asarray(spacing, float), dist)
    order = necks._order(lab, dist, depth / 8.0)
    n = lab.size
    basin = np.full(n, -1, np.int32)
    parent, size, group = (np.zeros(n, np.int32) for _ in range(3))
    necks._flood(lab, dist, order, float(depth), int(min_voxels), basin, parent, size, group)
    roots = np.flatnonzero(necks._is_root(basin, parent))
    grp = np.array([necks._find(group, int(r)) for r in roots], np.int64)
    sizes = size[roots].astype(np.int64)
    size[roots] = np.arange(1, len(roots) + 1, dtype=np.int32)
    out = np.empty(n, np.int32)
    necks._relabel(basin, parent, size, out)
    return out.reshape(lab.shape), roots, grp, sizes


@pytest.mark.parametrize("seed", range(6))
def test_flood_per_basin_gives_necks_flood_pieces(seed):
    # random unions of balls (some touching through necks, some apart) under random
    # spacings, depths and minimum sizes: the per-basin flood gives the per-voxel flood's
    # pieces, roots, groups and sizes exactly
    from tagcast.segmentation.chunked.necks import _cut_padded

    rng = np.random.default_rng(seed)
    shape = tuple(int(v) for v in rng.integers(12, 40, 3))
    g = np.ogrid[tuple(slice(0, n) for n in shape)]
    lab = np.zeros(shape, np.uint8)
    for _ in range(int(rng.integers(2, 9))):
        c = [rng.uniform(0, n) for n in shape]
        r = rng.uniform(2, 9)
        lab[sum((gi - ci) ** 2 for gi, ci in zip(g, c)) <= r * r] = 1
    spacing = tuple(float(v) for v in rng.uniform(0.6, 1.6, 3))
    depth, min_voxels = float(rng.uniform(0.5, 3.0)), int(rng.integers(1, 60))
    want, roots, grp, sizes = _pieces_by_necks_flood(lab, spacing, depth, min_voxels)
    assert len(roots) >= 1
    cut, r_xyz, g_xyz, s = _cut_padded(lab.copy(), tuple(slice(0, n) for n in shape), spacing,
                                       depth, min_voxels)
    assert np.ravel_multi_index(tuple(r_xyz.T), shape).tolist() == roots.tolist()
    assert np.ravel_multi_index(tuple(g_xyz.T), shape).tolist() == grp.tolist()
    assert s.tolist() == sizes.tolist()
    if len(roots) >= 2:
        np.testing.assert_array_equal(cut, want)
    else:
        assert cut is None
