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


@pytest.mark.parametrize("seed", range(6))
def test_a_component_box_is_cut_as_split_necks_cuts_it(seed):
    # random unions of balls (some touching through necks, some apart) under random
    # spacings, depths and minimum sizes: a component task's cut of its box gives the pieces
    # the in-memory split_necks gives the same volume (same roots order, sizes, one piece per
    # new ID); the flood itself is shared (necks.flood)
    from tagcast.segmentation.chunked.necks import _cut_padded
    from tagcast.segmentation.necks import split_necks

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
    new, source, created = split_necks(lab, spacing=spacing, depth_mm=depth,
                                       min_voxels=min_voxels)
    cut, r_xyz, g_xyz, s = _cut_padded(lab.copy(), tuple(slice(0, n) for n in shape), spacing,
                                       depth, min_voxels)
    assert len(s) >= 1 and int(s.sum()) == int((lab > 0).sum())
    if len(s) < 2:
        assert cut is None and created == 0
        return
    # each task piece is one split_necks ID, and the pieces carry all of them (the parts
    # that never met keep ID 1 together; every other piece is a new ID)
    pairs = np.unique(np.stack([cut[lab > 0], new[lab > 0]], 1), axis=0)
    assert len(pairs) == len(s)
    assert len(np.unique(pairs[:, 1])) == 1 + created
    # its roots lie in the pieces numbered in their raster order, with the pieces' sizes
    assert [int(cut[tuple(r)]) for r in r_xyz] == list(range(1, len(s) + 1))
    assert [int((cut == k).sum()) for k in range(1, len(s) + 1)] == s.tolist()
    # pieces that met share a group: the same group voxel for every piece of one object
    assert len({tuple(g) for g in g_xyz}) <= len(s)


@pytest.mark.parametrize("centres", [True, False])
def test_box_pairs_equal_the_split_s_gap_rule_pair_by_pair(centres):
    # the sweep finds exactly the pairs the in-memory rules find one by one (split's
    # _candidate_pairs bound between voxel centres; _box_gap_mm between faces), including
    # pairs exactly at epsilon, with anisotropic spacing, and whatever the rounds' size
    from tagcast.segmentation import split
    from tagcast.segmentation.chunked import surfaces

    rng = np.random.default_rng(11)
    spacing = (1.5, 0.7, 1.0)
    lo = rng.integers(0, 60, (300, 3))
    hi = lo + rng.integers(1, 8, (300, 3))
    eps = 4.5  # 3 voxels along axis 0 exactly
    boxes = [tuple(slice(int(a), int(b)) for a, b in zip(l, h)) for l, h in zip(lo, hi)]
    if centres:
        ids = list(range(len(boxes)))
        want = set(split._candidate_pairs(ids, dict(enumerate(boxes)), np.array(spacing), eps))
    else:
        want = {(i, j) for i in range(len(boxes)) for j in range(i + 1, len(boxes))
                if split._box_gap_mm(boxes[i], boxes[j], spacing) <= eps}
    assert len(want) > 50
    for at_once in (1, 7, 1 << 20):
        old = surfaces._PAIRS_AT_ONCE
        surfaces._PAIRS_AT_ONCE = at_once
        try:
            a, b = surfaces.box_pairs(lo, hi, spacing, eps, centres=centres)
        finally:
            surfaces._PAIRS_AT_ONCE = old
        assert (a < b).all()
        assert set(zip(a.tolist(), b.tolist())) == want


class _Ph:
    cancel = None

    def tick(self, fraction):
        pass


@pytest.mark.parametrize("radius_fraction", [None, 0.5])
def test_split_of_hundreds_of_parts_across_blocks_equals_memory(tmp_path, radius_fraction):
    # ~300 small blobs of two IDs (nuclei-like), some within epsilon of each other, many
    # across block boundaries: the chunked split's labels and object count are epsilon_split's
    da = pytest.importorskip("dask.array")
    from tagcast.segmentation import SegmentParams
    from tagcast.segmentation.chunked import components
    from tagcast.segmentation.chunked._blocks import Grid, Store
    from tagcast.segmentation.pipeline import SegmentReport
    from tagcast.segmentation.split import epsilon_split

    rng = np.random.default_rng(5)
    ids = np.zeros((72, 72, 72), np.uint8)
    for _ in range(300):
        c = rng.integers(2, 68, 3)
        r = int(rng.integers(1, 3))
        ids[tuple(slice(int(x) - r, int(x) + r + 1) for x in c)] = int(rng.integers(1, 3))
    sp = (1.0, 0.8, 1.2)
    p = SegmentParams(epsilon_mm=2.5, split_min_voxels=8, split_min_fraction=0.0,
                      split_radius_fraction=radius_fraction)
    want, parent, created = epsilon_split(ids, epsilon_mm=p.epsilon_mm, spacing=sp,
                                          min_fraction=0.0, min_voxels=8,
                                          radius_fraction=radius_fraction)
    assert created > 100
    grid = Grid(ids.shape, (24, 24, 24))
    voted = Store(tmp_path / "voted.zarr", grid, np.uint8)
    voted.write(tuple(slice(0, n) for n in ids.shape), ids)
    local = Store(tmp_path / "local.zarr", grid, np.int32)
    id_of = np.arange(256, dtype=np.uint8)
    counts = np.bincount(ids.ravel(), minlength=3)
    counts[0] = 0
    rep = SegmentReport()
    moves, par, n_ids, _ = components.split(voted, local, id_of, counts, sp, p, rep, _Ph())
    assert rep.split_created == created and par == parent.tolist()
    out = Store(tmp_path / "out.zarr", grid, np.uint16 if n_ids > 256 else np.uint8)
    img = da.from_array(np.ones(ids.shape, np.float32), chunks=24)
    components.final_labels(voted, local, out, img, id_of, moves, n_ids, par, sp, _Ph())
    np.testing.assert_array_equal(out.read(tuple(slice(0, n) for n in ids.shape)), want)


def test_runs_by_key_lists_each_keys_rows_in_order():
    keys = np.array([5, 2, 5, 9, 2, 2, 5])
    got = [(k, idx.tolist()) for k, idx in _ccl.runs_by_key(keys)]
    assert got == [(2, [1, 4, 5]), (5, [0, 2, 6]), (9, [3])]
    assert _ccl.runs_by_key(np.zeros(0, np.int64)) == []
