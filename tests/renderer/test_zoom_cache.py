"""Resolution that follows the zoom on a multiscale OME-Zarr (generated here): zooming into a
corner brings that corner's level-0 bricks into the cache within the budget while the far corner
stays coarse; with every wanted brick at level 0 the picture is the full-resolution render's."""

import numpy as np
import pytest

from tagcast.io import load_labels, load_volume
from tagcast.io.zarr_io import labels_path as zarr_labels
from tagcast.io.zarr_io import write_ome_zarr
from tagcast.model.camera import OrbitCamera
from tagcast.model.labels import labels_from_array
from tagcast.model.render_settings import RenderSettings
from tagcast.model.volume import Volume
from tagcast.renderer.renderer import OffscreenRenderer
from tagcast.renderer.zoom_cache import ZoomCache

from tests.renderer.test_render_modes import flat_lut

N, BRICK = 64, 16     # levels 64³, 32³, 16³: 4³, 2³ and 1 brick


def _corners_volume(n=N):
    """Two objects: a ball in the low corner and one in the high corner, the middle empty."""
    x, y, z = np.mgrid[:n, :n, :n].astype(float)
    lab = np.zeros((n, n, n), np.int32)
    lab[(x - 10) ** 2 + (y - 10) ** 2 + (z - 12) ** 2 < 9 ** 2] = 3
    lab[(x - 14) ** 2 + (y - 8) ** 2 + (z - 9) ** 2 < 4 ** 2] = 5
    lab[(x - n + 12) ** 2 + (y - n + 11) ** 2 + (z - n + 13) ** 2 < 9 ** 2] = 8
    data = (lab * 10 + np.random.default_rng(3).normal(0, 2, lab.shape)).astype(np.float32)
    aff = np.eye(4)
    return Volume(data, (1.0, 1.0, 1.0), aff), labels_from_array(lab, affine=aff, spacing=(1, 1, 1))


def _scene(tmp_path_factory, n):
    vol, labels = _corners_volume(n)
    path = tmp_path_factory.mktemp("zoom") / "corners.ome.zarr"
    write_ome_zarr(path, vol, labels, chunks=BRICK, n_levels=3)
    return path, zarr_labels(path), vol, labels


@pytest.fixture(scope="module")
def zarr_scene(tmp_path_factory):
    return _scene(tmp_path_factory, N)


@pytest.fixture(scope="module")
def sparse_scene(tmp_path_factory):
    """96³: the middle bricks are empty with their neighbours, so the rays skip them."""
    return _scene(tmp_path_factory, 96)


def _coarse(path, lpath):
    vol = load_volume(path, level=2)
    return vol, load_labels(lpath, like=vol, level=2)


def _corner_camera(vol):
    cam = OrbitCamera.framing(vol.affine, vol.data.shape, azimuth=30, elevation=20)
    cam.target = (np.asarray(vol.affine) @ [11.0, 10.0, 11.0, 1.0])[:3]
    cam.zoom = 3.0
    return cam


def _run(zc, off, cam, lut, settings, size, frames=60):
    for n in range(frames):
        zc.frame(cam, size, settings)
        zc.wait_inflight()             # threaded: the reader's bricks are uploaded next frame
        off.frame(cam, lut, settings)
        assert not zc.over_budget and zc.gpu_bytes() <= zc.budget_bytes
        if zc.pending == 0:
            return n + 1
    raise AssertionError(f"still {zc.pending} bricks pending after {frames} frames")


@pytest.mark.parametrize("threaded", [False, True], ids=["gl-thread", "reader-thread"])
def test_zooming_into_a_corner_makes_its_bricks_finest_within_the_budget(gl_ctx, zarr_scene, threaded):
    path, lpath, full_vol, _ = zarr_scene
    vol, labels = _coarse(path, lpath)
    lut = flat_lut(labels, alpha=0.8)
    settings = RenderSettings(mode="membership", shading=True, background=(0, 0, 0, 1))
    size = (96, 96)
    budget = 700_000       # bytes: the coarse textures, the page table and ~22 bricks
    with OffscreenRenderer(vol, labels, size, ctx=gl_ctx) as off:
        zc = ZoomCache(off.renderer, path, lpath, budget, coarse_labels=labels, brick=BRICK,
                       loads_per_frame=3, threaded=threaded)
        try:
            assert zc.virtual.n_slots - 1 < zc.grid.count(0)      # level 0 does not fit whole
            assert zc.pending == 0 and zc.resident_levels() == {2: 1}
            cam = OrbitCamera.framing(full_vol.affine, full_vol.data.shape, azimuth=30, elevation=20)
            _run(zc, off, cam, lut, settings, (24, 24))        # framed small: coarse is enough
            assert 0 not in zc.resident_levels()
            cam = _corner_camera(full_vol)
            frames = _run(zc, off, cam, lut, settings, size)
            assert frames > 1                                  # it came over several frames
            lv = zc.virtual.page.level_map()
            assert lv[0, 0, 0] == 0                            # the zoomed corner: level 0
            assert lv[3, 3, 3] > 0                             # the far corner: coarser
            assert zc.loaded <= zc.virtual.n_slots + zc.virtual.cache.evictions
            assert "pending" in zc.status_text() and "finest level 0" in zc.status_text()
            img = off.read()
        finally:
            zc.detach()
    assert img[..., :3].any()


def test_every_wanted_brick_at_level_0_draws_the_full_resolution_picture(gl_ctx, sparse_scene):
    path, lpath, full_vol, full_labels = sparse_scene
    vol, labels = _coarse(path, lpath)
    lut = flat_lut(labels, alpha=0.8)
    cam = _corner_camera(full_vol)
    size = (80, 72)
    for settings in (RenderSettings(mode="membership", shading=True, background=(0, 0, 0, 1)),
                     RenderSettings(mode="nearest", shading=False, background=(0, 0, 0, 1))):
        pixels = [(x, y) for x in range(0, size[0], 7) for y in range(0, size[1], 7)]
        with OffscreenRenderer(full_vol, full_labels, size, ctx=gl_ctx) as ref:
            want = ref.frame(cam, lut, settings).copy()
            want_picks = [ref.renderer.pick(x, y) for x, y in pixels]
        with OffscreenRenderer(vol, labels, size, ctx=gl_ctx) as off:
            coarse = off.frame(cam, lut, settings).copy()     # the coarse level's own picture
            zc = ZoomCache(off.renderer, path, lpath, 8 << 20, coarse_labels=labels, brick=BRICK,
                           quality=64.0, loads_per_frame=16)
            try:
                _run(zc, off, cam, lut, settings, size)
                assert set(zc.resident_levels()) == {0, 2}     # the wanted ones are all level 0
                off.renderer.measure_samples = True
                got = off.frame(cam, lut, settings).copy()
                # 3D picking reads the ID buffer the raymarch drew: it picks what the cache shows
                got_picks = [off.renderer.pick(x, y) for x, y in pixels]
                assert off.last_stats.skipped_fraction > 0.1   # empty bricks are skipped
                assert zc.unknown_voxels == 0
            finally:
                zc.detach()
        assert want[..., :3].any()
        assert not np.array_equal(coarse, want)
        assert np.array_equal(got, want)
        assert got_picks == want_picks and any(v is not None for v in want_picks)


def test_brick_reads_decompress_each_file_chunk_once(zarr_scene):
    from tagcast.io.zarr_io import LevelReader
    from tagcast.renderer.brick_cache import BrickGrid, brick_block
    from tagcast.renderer.zoom_cache import ChunkCache, _Blocks

    path, _, full_vol, _ = zarr_scene
    reader = LevelReader(path, level=0)
    chunks = ChunkCache()
    blocks = _Blocks(reader, chunks)
    grid = BrickGrid(reader.shape, BRICK, 3)
    a = brick_block(blocks, grid, (0, 1, 1, 1))          # with its apron: 3 chunks per axis
    assert chunks.reads == 27
    assert np.array_equal(a, brick_block(np.asarray(full_vol.data), grid, (0, 1, 1, 1)).astype(a.dtype))
    brick_block(blocks, grid, (0, 1, 1, 1))
    assert chunks.reads == 27                            # the same brick again: no chunk read
    brick_block(blocks, grid, (0, 2, 1, 1))
    assert chunks.reads == 36                            # the neighbour: only its new x chunks
    small = ChunkCache(max_bytes=1)
    brick_block(_Blocks(reader, small), grid, (0, 1, 1, 1))
    assert len(small._chunks) == 1 and small.reads == 27    # the bound holds (one chunk kept)


@pytest.mark.parametrize("dtype", [np.uint8, np.int16, np.uint16])
def test_the_compaction_table_gives_each_value_its_compact_id_and_flags_the_rest(dtype):
    from tagcast.renderer.zoom_cache import compaction_table

    values = np.array([0, 3, 7, 100] if dtype == np.uint8 else [-5, 0, 3, 7, 1000], np.int64)
    ids, unknown = compaction_table(values, dtype, np.uint8)
    raw = np.random.default_rng(1).choice(np.append(values, [5, 101]), size=(9, 8, 7)).astype(dtype)
    key = raw.view(np.dtype(f"u{np.dtype(dtype).itemsize}"))
    got, bad = ids[key], unknown[key]
    # the per-voxel search it replaces: the index in the sorted values, 0 for values not there
    idx = np.minimum(np.searchsorted(values, raw.astype(np.int64)), len(values) - 1)
    miss = values[idx] != raw
    assert np.array_equal(bad, miss) and miss.any()
    assert np.array_equal(got, np.where(miss, 0, idx))
    assert compaction_table(values, np.uint32, np.uint8) is None     # wide labels: searched


def test_the_atlases_grow_with_the_bricks_and_one_id_bricks_run_no_normal_kernel(gl_ctx, zarr_scene,
                                                                                 monkeypatch):
    import tagcast.renderer.normals as normals

    calls = []
    real = normals.membership_normals

    def counted(ids, region=None):
        calls.append(ids.shape)
        return real(ids, region)
    monkeypatch.setattr(normals, "membership_normals", counted)
    path, lpath, full_vol, _ = zarr_scene
    vol, labels = _coarse(path, lpath)
    lut = flat_lut(labels, alpha=0.8)
    settings = RenderSettings(mode="membership", shading=True, background=(0, 0, 0, 1))
    with OffscreenRenderer(vol, labels, (64, 64), ctx=gl_ctx) as off:
        zc = ZoomCache(off.renderer, path, lpath, 4 << 20, coarse_labels=labels, brick=BRICK,
                       quality=64.0, loads_per_frame=16)
        try:
            vb = zc.virtual
            start = vb.gpu_bytes()
            assert zc.gpu_bytes() <= off.renderer.textures.gpu_bytes() + vb.max_gpu_bytes() <= zc.budget_bytes
            _run(zc, off, _corner_camera(full_vol), lut, settings, (64, 64))
            assert vb.growths >= 1 and vb.gpu_bytes() > start
            assert vb.gpu_bytes() <= vb.max_gpu_bytes()
            # one ID (background or an object's inside) over a brick's reach: no boundary there
            assert 0 < len(calls) < zc.loaded
            assert zc.unknown_voxels == 0
        finally:
            zc.detach()
