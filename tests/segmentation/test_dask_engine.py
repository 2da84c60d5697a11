"""The chunked engine (segmentation.chunked) against the in-memory pipeline, in this process.

The real-cluster runs (scheduler and worker processes, the CLI) are in
tests/cli/test_segment_dask.py; here the block tasks run synchronously, so each test is a few
seconds.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

da = pytest.importorskip("dask.array")
pytest.importorskip("zarr")

from tagcast.segmentation import SegmentationError, SegmentParams, segment  # noqa: E402
from tagcast.segmentation.chunked import check_params, segment_chunked  # noqa: E402
from tagcast.segmentation.chunked import components  # noqa: E402
from tagcast.segmentation.chunked._blocks import Grid, Store  # noqa: E402


def engine_params(**changes) -> SegmentParams:
    """The defaults (the modality's, resolved by both engines alike) with ``changes``."""
    return SegmentParams(**changes)


def _ari(a, b) -> float:
    a = np.asarray(a, np.int64).ravel()
    b = np.asarray(b, np.int64).ravel()
    nb = int(b.max()) + 1
    c = np.bincount(a * nb + b).astype(float)
    c = np.pad(c, (0, (-len(c)) % nb)).reshape(-1, nb)
    comb = lambda x: x * (x - 1) / 2.0  # noqa: E731
    s, sa, sb, n = comb(c).sum(), comb(c.sum(1)).sum(), comb(c.sum(0)).sum(), comb(c.sum())
    exp = sa * sb / n
    return float((s - exp) / (0.5 * (sa + sb) - exp))


@pytest.fixture(scope="module")
def phantom():
    """96³: two far-apart balls of one class (the epsilon split makes two objects of them),
    two other classes, a shading ramp (the bias field runs) and noise."""
    n = 96
    x, y, z = np.mgrid[:n, :n, :n]
    img = np.full((n, n, n), 100.0, np.float32)
    img[(x - 20) ** 2 + (y - 20) ** 2 + (z - 40) ** 2 < 12 ** 2] = 300
    img[(x - 75) ** 2 + (y - 75) ** 2 + (z - 50) ** 2 < 12 ** 2] = 300
    img[(x - 50) ** 2 + (y - 50) ** 2 + (z - 70) ** 2 < 10 ** 2] = 600
    img[10:30, 60:90, 10:30] = 450
    img *= (1.0 + 0.15 * x / n).astype(np.float32)
    img += np.random.default_rng(1).normal(0, 25, img.shape).astype(np.float32)
    return img


@pytest.fixture(scope="module")
def reference(phantom):
    return segment(phantom, k=5, params=engine_params())


def _whole(store):
    return store.read(tuple(slice(0, n) for n in store.grid.shape))


def test_slab_chunks_give_the_in_memory_labels_exactly(phantom, reference, tmp_path):
    # chunks spanning axes 1 and 2 whole: Fisher visits the voxels in raster order as in memory
    res = segment_chunked(da.from_array(phantom, chunks=(32, 96, 96)), k=5,
                          params=engine_params(), scratch=tmp_path)
    assert res.report.split_created == reference.report.split_created >= 1  # the split ran
    np.testing.assert_array_equal(_whole(res.labels), reference.labels)
    assert [(o.id, o.voxel_count, o.bbox, o.cluster) for o in res.objects] == \
        [(o.id, o.voxel_count, o.bbox, o.cluster) for o in reference.objects]
    for a, b in zip(res.objects, reference.objects):
        assert a.mean_intensity == pytest.approx(b.mean_intensity, rel=1e-9)
        assert a.centroid == pytest.approx(b.centroid, rel=1e-9)
    assert res.report.vote_changes == reference.report.vote_changes
    assert res.report.fisher_moves == reference.report.fisher_moves
    assert res.report.bias_field_range == pytest.approx(reference.report.bias_field_range)
    assert res.report.intensity_range == reference.report.intensity_range


def test_cubic_chunks_give_the_in_memory_labels(phantom, reference, tmp_path):
    # 8 blocks of 48³: the vote's halos, the split's joins across faces, edges and corners,
    # and the Fisher chain over raster slabs reproduce memory; k-means sums differ in last bits
    res = segment_chunked(da.from_array(phantom, chunks=48), k=5, params=engine_params(),
                          scratch=tmp_path)
    np.testing.assert_array_equal(_whole(res.labels), reference.labels)
    assert res.engine["fisher_order"] == "raster"
    assert res.report.kmeans_inertia == pytest.approx(reference.report.kmeans_inertia, rel=1e-9)
    assert res.report.j_after == pytest.approx(reference.report.j_after, rel=1e-9)


def test_fisher_block_order_beyond_the_budget_is_reported(phantom, reference, tmp_path):
    # a task budget below a raster slab: the sweep goes block by block and says so; on this
    # phantom (Fisher moves ~10 % of the voxels, the guard's budget goes to the first ones met)
    # the labels then differ from memory's — the measured gap is in docs/scale.md (the neck
    # split off in both: a budget this small also leaves its spanning components whole)
    params = engine_params(necks=False)
    res = segment_chunked(da.from_array(phantom, chunks=48), k=5, params=params,
                          scratch=tmp_path, task_budget=1 << 20)
    assert res.engine["fisher_order"] == "blocks"
    assert any("block by block" in w for w in res.report.warnings)
    lab = _whole(res.labels)
    assert 0.9 < np.mean(lab == segment(phantom, k=5, params=params).labels) < 1.0
    assert res.report.fisher_moves > 0


def test_same_seed_same_labels_any_order(phantom, tmp_path):
    a = segment_chunked(da.from_array(phantom[:64, :64, :64], chunks=32), k=4,
                        scratch=tmp_path / "a")
    b = segment_chunked(da.from_array(phantom[:64, :64, :64], chunks=32), k=4,
                        scratch=tmp_path / "b")
    np.testing.assert_array_equal(_whole(a.labels), _whole(b.labels))


def _voted_store(tmp_path, ids, chunks):
    grid = Grid(ids.shape, chunks)
    st = Store(tmp_path / "voted.zarr", grid, np.uint8)
    st.write(tuple(slice(0, n) for n in ids.shape), ids)
    return st, Store(tmp_path / "local.zarr", grid, np.int32)


def test_components_join_across_a_block_corner_only(tmp_path):
    # a chain of voxels that crosses from block (0,0,0) to (1,1,1) through the shared corner
    # only is one component; a far blob of the same ID is split off as a new object
    ids = np.zeros((32, 32, 32), np.uint8)
    for i in range(10, 22):
        ids[i, i, i] = 1
    ids[2:6, 26:30, 2:6] = 1
    voted, local = _voted_store(tmp_path, ids, (16, 16, 16))
    params = SegmentParams(epsilon_mm=5.0, split_min_voxels=5, split_min_fraction=0.01)

    class Ph:
        cancel = None

        def tick(self, f):
            pass

    class Rep:
        split_created = 0

    id_of = np.arange(256, dtype=np.uint8)
    counts = np.bincount(ids.ravel(), minlength=2)
    counts[0] = 0
    rep = Rep()
    moves, parent, n_ids, _ = components.split(voted, local, id_of, counts, (1.0, 1.0, 1.0),
                                               params, rep, Ph())
    assert rep.split_created == 1
    out = Store(tmp_path / "out.zarr", voted.grid, np.uint8)
    img = da.from_array(np.ones(ids.shape, np.float32), chunks=16)
    objs = components.final_labels(voted, local, out, img, id_of, moves, n_ids, parent,
                                   (1.0, 1.0, 1.0), Ph())
    lab = _whole(out)
    assert n_ids == 3 and parent == [0, 1, 1]
    assert len(np.unique(lab[ids == 1][lab[ids == 1] > 0])) == 2
    diag = lab[np.arange(10, 22), np.arange(10, 22), np.arange(10, 22)]
    assert len(set(diag.tolist())) == 1  # the diagonal chain stayed one object
    assert sorted(o.voxel_count for o in objs) == [12, 64]


@pytest.mark.parametrize("change, field", [({"edges": True}, "edges"),
                                           ({"equalize": "global"}, "equalize"),
                                           ({"vote_gate": 0.5}, "vote_gate")])
def test_unsupported_parameters_are_refused_by_name(change, field):
    with pytest.raises(SegmentationError, match=f"SegmentParams.{field}.*--engine memory"):
        check_params(SegmentParams(**change))


def test_halo_deeper_than_a_chunk_is_refused(phantom, tmp_path):
    with pytest.raises(SegmentationError, match="chunk"):
        segment_chunked(da.from_array(phantom[:64, :64, :64], chunks=16), k=3,
                        params=engine_params(lowpass="gaussian", lowpass_sigma=5.0),
                        scratch=tmp_path)


def test_every_modality_default_is_run_not_replaced(tmp_path):
    # the engine runs the modality's defaults (the neck split included) as memory does:
    # nothing is switched off with a warning, and an explicit necks=true is accepted
    img = np.random.default_rng(0).normal(100, 20, (40, 40, 40)).astype(np.float32)
    img[10:20, 10:20, 10:20] = 400
    res = segment_chunked(da.from_array(img, chunks=20), k=3, scratch=tmp_path)
    ref = segment(img, k=3)
    assert not [w for w in res.report.warnings if "not run by the dask engine" in w]
    assert res.params == ref.params
    np.testing.assert_array_equal(_whole(res.labels), ref.labels)
    check_params(SegmentParams(necks=True))


@pytest.mark.skipif("inner_background" not in {f.name for f in dataclasses.fields(SegmentParams)},
                    reason="no inner background in this pipeline")
def test_inner_background_across_blocks_as_in_memory(tmp_path):
    # a dark cavity inside a bright body, crossing the block boundaries on all three axes:
    # its 6-connected parts are joined across faces and it becomes cluster 1 as in memory
    n = 64
    x, y, z = np.mgrid[:n, :n, :n]
    img = np.full((n, n, n), 20.0, np.float32)
    img[(x - 32) ** 2 + (y - 32) ** 2 + (z - 32) ** 2 < 26 ** 2] = 300
    img[(x - 30) ** 2 + (y - 32) ** 2 + (z - 32) ** 2 < 8 ** 2] = 20
    img[(x - 44) ** 2 + (y - 44) ** 2 + (z - 30) ** 2 < 5 ** 2] = 600
    img += np.random.default_rng(2).normal(0, 15, img.shape).astype(np.float32)
    params = engine_params(inner_background=True)
    ref = segment(img, k=3, params=params)
    res = segment_chunked(da.from_array(img, chunks=32), k=3, params=params, scratch=tmp_path)
    assert ref.report.inner_background_voxels > 1000
    assert res.report.inner_background_voxels == ref.report.inner_background_voxels
    np.testing.assert_array_equal(_whole(res.labels), ref.labels)
    assert [(o.id, o.cluster) for o in res.objects] == [(o.id, o.cluster) for o in ref.objects]


@pytest.mark.skipif("spatial_prior" not in {f.name for f in dataclasses.fields(SegmentParams)},
                    reason="no Potts field in this pipeline")
@pytest.mark.parametrize("chunks", [32, 27])
def test_potts_field_with_halos_as_in_memory(tmp_path, chunks):
    # spatial_prior="mrf": ICM passes over 8 parity classes, a halo of 8 voxels per pass and
    # the model re-estimated from summed block statistics give memory's labels exactly; at
    # chunks 27 the padded blocks start at odd voxels (19), so the class pairs' local parity
    # order is (1, 0) there
    n = 64
    x, y, z = np.mgrid[:n, :n, :n]
    img = np.full((n, n, n), 100.0, np.float32)
    img[(x - 20) ** 2 + (y - 20) ** 2 + (z - 30) ** 2 < 12 ** 2] = 300
    img[(x - 40) ** 2 + (y - 20) ** 2 + (z - 45) ** 2 < 8 ** 2] = 600
    img[30:50, 5:20, 5:20] = 450
    img += np.random.default_rng(1).normal(0, 40, img.shape).astype(np.float32)
    params = engine_params(spatial_prior="mrf")
    ref = segment(img, k=5, params=params)
    res = segment_chunked(da.from_array(img, chunks=chunks), k=5, params=params,
                          scratch=tmp_path)
    assert sum(ref.report.vote_changes) > 100
    assert res.report.vote_changes == ref.report.vote_changes
    np.testing.assert_array_equal(_whole(res.labels), ref.labels)


class _Ph:
    cancel = None

    def tick(self, f):
        pass


def _dumbbells(n=64):
    """ID 1: a dumbbell whose neck crosses the block faces at 32 on every axis, and one inside
    block (0, 0, 1); ID 2: a dumbbell inside block (0, 0, 0) and a plain ball."""
    g = np.ogrid[:n, :n, :n]

    def ball(c, r):
        return sum((gi - ci) ** 2 for gi, ci in zip(g, c)) <= r * r

    ids = np.zeros((n, n, n), np.uint8)
    for a, b, r, rod, v in (((22, 30, 30), (42, 34, 34), 8, 2, 1),
                            ((8, 8, 40), (8, 8, 56), 5, 1, 1),
                            ((8, 8, 6), (8, 22, 6), 5, 1, 2)):
        ids[ball(a, r) | ball(b, r)] = v
        for t in np.linspace(0, 1, 80):
            p = [round(x + t * (y - x)) for x, y in zip(a, b)]
            ids[tuple(slice(q - rod, q + rod + 1) for q in p)] = v
    ids[ball((50, 12, 50), 6)] = 2
    return ids


@pytest.mark.parametrize("budget", [1 << 30, 1 << 16])
def test_neck_split_across_blocks_as_in_memory(tmp_path, budget):
    # the chunked neck split cuts each component on its own box (the in-block ones by block
    # tasks, the spanning one by a task of its own) and numbers the pieces as split_necks does;
    # a spanning component whose box exceeds the task budget is left whole, with a warning
    from tagcast.segmentation.chunked import necks as chunked_necks
    from tagcast.segmentation.necks import split_necks
    from tagcast.segmentation.pipeline import SegmentReport
    from tagcast.segmentation.split import epsilon_split

    ids = _dumbbells()
    sp = (1.0, 1.2, 0.8)
    p = SegmentParams(epsilon_mm=5.0, split_min_voxels=20, split_min_fraction=0.005,
                      neck_depth_mm=2.0)
    eps, _, _ = epsilon_split(ids, epsilon_mm=p.epsilon_mm, spacing=sp,
                              min_fraction=p.split_min_fraction, min_voxels=p.split_min_voxels)
    expected, source, created = split_necks(eps, spacing=sp, depth_mm=p.neck_depth_mm,
                                            min_voxels=p.split_min_voxels)
    assert created >= 3  # both ID-1 dumbbells and the ID-2 one are cut
    voted, local = _voted_store(tmp_path, ids, (32, 32, 32))
    id_of = np.arange(256, dtype=np.uint8)
    counts = np.bincount(ids.ravel(), minlength=3)
    counts[0] = 0
    rep = SegmentReport()
    moves, parent, n_split, comps = components.split(voted, local, id_of, counts, sp, p, rep,
                                                     _Ph())
    cuts, src, n_ids = chunked_necks.split(local, comps, comps.ids(), n_split, tmp_path, sp, p,
                                           rep, _Ph(), budget_bytes=budget)
    out = Store(tmp_path / "out.zarr", voted.grid, np.uint8)
    img = da.from_array(np.ones(ids.shape, np.float32), chunks=32)
    components.final_labels(voted, local, out, img, id_of, moves, n_ids,
                            [parent[s] for s in src], sp, _Ph(), necks=cuts)
    lab = _whole(out)
    spanning = (slice(12, 52), slice(20, 44), slice(20, 44))
    if budget > 1 << 20:
        assert rep.neck_split_created == created and src.tolist() == source.tolist()
        np.testing.assert_array_equal(lab, expected)
        assert not rep.warnings
    else:
        assert rep.neck_split_created == created - 1
        assert any("left 1 component(s) whole" in w for w in rep.warnings)
        assert len(np.unique(lab[spanning][ids[spanning] == 1])) == 1  # not cut
        outside = np.ones(ids.shape, bool)
        outside[spanning] = False
        assert len(np.unique(lab[outside & (ids > 0)])) == len(np.unique(expected[outside & (ids > 0)]))


def _crop(path, box):
    nib = pytest.importorskip("nibabel")
    return np.asarray(nib.load(path).dataobj)[box].astype(np.float32)


@pytest.mark.parametrize("name, box, chunks", [
    ("example_ct.nii.gz", (slice(13, 109), slice(5, 101), slice(8, 104)), 48),
    ("example_mr_sm.nii.gz", (slice(10, 106), slice(0, 91), slice(0, 20)), (32, 32, 20))])
def test_real_scan_crops_at_default_parameters_as_in_memory(totalseg_dir, name, box, chunks,
                                                            tmp_path):
    # issue 22 item 3 at the defaults: the CT crop (96³; HU centres, vote, inner background,
    # epsilon split, neck split) and the MR crop (96×91×20, its whole depth; Potts field, ...)
    # give the in-memory engine's labels and objects exactly
    img = _crop(totalseg_dir / name, box)
    ref = segment(img, k=5, spacing=(3.0, 3.0, 3.0))
    res = segment_chunked(da.from_array(img, chunks=chunks), k=5, spacing=(3.0, 3.0, 3.0),
                          scratch=tmp_path)
    assert ref.params.necks and ref.report.neck_split_created > 0
    assert res.params == ref.params and not res.report.warnings
    assert res.report.neck_split_created == ref.report.neck_split_created
    assert res.report.split_created == ref.report.split_created
    np.testing.assert_array_equal(_whole(res.labels), ref.labels)
    assert [(o.id, o.voxel_count, o.bbox, o.cluster) for o in res.objects] == \
        [(o.id, o.voxel_count, o.bbox, o.cluster) for o in ref.objects]


def test_block_reads_and_writes_equal_zarrs_own(tmp_path):
    # Store.read assembles a region from the memory-mapped chunk files (a halo read then
    # touches only the neighbours' planes) and Store.write of whole chunks writes the files
    # zarr would: zarr reads back what was written, Store.read gives zarr's values, chunks
    # never written read as 0, a write of part of a chunk and a store of another layout go
    # through zarr
    import zarr

    rng = np.random.default_rng(3)
    grid = Grid((50, 41, 23), (16, 16, 10))
    for dtype in (np.float32, np.uint8, np.int32):
        store = Store(tmp_path / f"s_{np.dtype(dtype).name}.zarr", grid, dtype)
        full = rng.uniform(0, 100, grid.shape).astype(dtype)
        store.write((slice(0, 32), slice(0, 41), slice(0, 23)), full[:32])  # whole chunks
        store.write((slice(32, 48), slice(16, 32), slice(20, 23)), full[32:48, 16:32, 20:])
        store.write((slice(33, 40), slice(0, 5), slice(0, 7)), full[33:40, :5, :7])  # part
        expect = np.zeros_like(full)
        expect[:32] = full[:32]
        expect[32:48, 16:32, 20:] = full[32:48, 16:32, 20:]
        expect[33:40, :5, :7] = full[33:40, :5, :7]
        full = expect
        assert store._raw_layout() == "c/"
        np.testing.assert_array_equal(np.asarray(zarr.open_array(store.path, mode="r")[...]),
                                      full)
        for _ in range(100):
            lo = [int(rng.integers(0, n)) for n in grid.shape]
            region = tuple(slice(a, int(rng.integers(a + 1, n + 1)))
                           for a, n in zip(lo, grid.shape))
            got = store.read(region)
            assert got.dtype == np.dtype(dtype)
            np.testing.assert_array_equal(got, full[region])
    zarr.create_array(store=str(tmp_path / "z.zarr"), shape=grid.shape, chunks=grid.chunks,
                      dtype=np.float32, fill_value=0, overwrite=True)  # compressed (default)
    other = Store(tmp_path / "z.zarr", grid, np.float32, create=False)
    other.write((slice(0, 50), slice(0, 41), slice(0, 23)), np.ones(grid.shape, np.float32))
    assert other._raw_layout() is None
    assert other.read((slice(10, 40), slice(5, 30), slice(0, 23))).sum() == 30 * 25 * 23
