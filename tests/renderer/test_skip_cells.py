"""Fine skipping cells (tagcast.renderer.skip_cells): exact footprints, codes, and exact pictures."""

from __future__ import annotations

import numpy as np
import pytest

from tagcast.errors import TagcastError
from tagcast.model.labels import labels_from_array
from tagcast.model.render_settings import RenderSettings
from tagcast.model.volume import Volume
from tagcast.renderer.bricks import with_empty_distance
from tagcast.renderer.renderer import VolumeRenderer
from tagcast.renderer.skip_cells import MULTI, SkipCells, bricks_to_cells, cell_grid, skip_cell_size

from tests.renderer.test_render_modes import camera_for, flat_lut

# ---- CPU structure --------------------------------------------------------------------------
def brute_set(ids, C, c, sub=None):
    """IDs sampling can read in cell c (or its sub-cell): voxels c·C .. (c + 1)·C per axis
    (clamped), or for a sub-cell, its half-size box plus one upper layer."""
    sl = []
    for a, (ci, n) in enumerate(zip(c, ids.shape)):
        lo, size = ci * C, C
        if sub is not None and C > 1:
            size = C // 2
            lo += ((sub >> a) & 1) * size
        sl.append(slice(lo, min(lo + size, n - 1) + 1))
    return set(np.unique(ids[tuple(sl)]).tolist())


def blobs(shape, seed, n_blobs=15, max_id=9, dtype=np.uint8):
    rng = np.random.default_rng(seed)
    ids = np.zeros(shape, dtype)
    for _ in range(n_blobs):
        c = [rng.integers(0, n) for n in shape]
        ids[tuple(slice(max(v - 1, 0), v + 2) for v in c)] = rng.integers(1, max_id)
    return ids


@pytest.mark.parametrize("shape,C", [((9, 7, 5), 2), ((17, 13, 11), 4), ((6, 5, 7), 1), ((20, 3, 9), 8)])
def test_cell_and_sub_cell_sets_equal_brute_force(shape, C):
    ids = blobs(shape, 3)
    sc = SkipCells(ids, C)
    for c in np.ndindex(*cell_grid(shape, C)):
        want = brute_set(ids, C, c)
        assert sc.cell_id_set(*c) == want, c
        assert (sc.single[c] == MULTI) == (len(want) > 1)
        if len(want) > 1:
            for s in range(8):
                assert sc.cell_id_set(*c, sub=s) == brute_set(ids, C, c, s), (c, s)


def test_fortran_ordered_labels_give_the_same_cells():
    ids = blobs((14, 9, 11), 4)
    a, b = SkipCells(ids, 2), SkipCells(np.asfortranarray(ids), 2)
    assert np.array_equal(a.single, b.single) and np.array_equal(a.keys, b.keys)


def test_region_updates_equal_a_rebuild_also_with_new_and_bigger_ids():
    ids = blobs((24, 18, 10), 5)
    sc = SkipCells(ids, 2, n_ids=9)
    edits = [((slice(4, 6), slice(3, 5), slice(0, 2)), 4),      # on cell faces: neighbours change
             ((slice(10, 24), slice(0, 18), slice(5, 10)), 0),  # an erase to the volume's edge
             ((slice(0, 1), slice(17, 18), slice(9, 10)), 40)]  # a new, larger ID in a corner voxel
    for region, value in edits:
        ids[region] = value
        sc.update(ids, region)
    fresh = SkipCells(ids, 2, n_ids=41)
    assert np.array_equal(sc.single, fresh.single) and np.array_equal(sc.keys, fresh.keys)


def brute_codes(ids, C, focus):
    grid = cell_grid(ids.shape, C)
    f = lambda i: i != 0 and i < len(focus) and focus[i]  # noqa: E731
    out = np.zeros(grid, np.uint32)
    for c in np.ndindex(*grid):
        s = brute_set(ids, C, c)
        if not any(f(i) for i in s):
            continue
        needs = any(i != 0 and not f(i) for i in s)
        single = next(iter(s)) if len(s) == 1 else 0
        # a one-ID cell marks all its sub-cells (those past the volume's edge are never sampled)
        mask = (sum(1 << k for k in range(8) if any(f(i) for i in brute_set(ids, C, c, k)))
                if C > 1 and len(s) > 1 else 0xFF)
        out[c] = 1 | (needs << 1) | (single << 2) | (mask << 24)
    return out


@pytest.mark.parametrize("C", [2, 4])
def test_codes_equal_brute_force_for_every_focus(C):
    ids = blobs((13, 11, 9), 6, max_id=5)
    sc = SkipCells(ids, C, n_ids=5)
    rng = np.random.default_rng(0)
    for _ in range(6):
        focus = rng.random(5) < 0.5
        assert np.array_equal(sc.codes(focus), brute_codes(ids, C, focus))


def test_context_marks_cells_visible_with_all_sub_cells():
    ids = blobs((8, 8, 8), 7, max_id=3)
    sc = SkipCells(ids, 2, n_ids=3)
    also = np.zeros(cell_grid(ids.shape, 2), bool)
    also[1, 2, 3] = True
    codes = sc.codes(np.array([False, False, False]), also)
    assert (codes & 1).sum() == 1 and codes[1, 2, 3] >> 24 == 0xFF


def test_cell_size_choice_and_brick_spreading():
    assert skip_cell_size((256, 256, 256)) == 2
    assert skip_cell_size((1024, 734, 672)) == 8      # the grid stays near 4 M cells
    assert skip_cell_size((64, 64, 64), brick=4) == 2
    per_brick = np.zeros((2, 1, 1), bool)
    per_brick[1] = True
    cells = bricks_to_cells(per_brick, 8, 2, cell_grid((13, 5, 3), 2))
    assert cells.shape == (7, 3, 2) and not cells[:4].any() and cells[4:].all()
    with pytest.raises(TagcastError, match="power of two"):
        SkipCells(np.zeros((4, 4, 4), np.uint8), 3)


# ---- pictures -------------------------------------------------------------------------------
def edge_scene(shape=(37, 29, 23)):
    """Objects touching every face of an odd-sized volume, a thin plate and a three-object cell."""
    lab = np.zeros(shape, np.uint8)
    nx, ny, nz = shape
    lab[0:5, 3:12, 4:15] = 1                  # on the x = 0 face
    lab[nx - 3:, ny - 6:, :] = 2              # on the x, y and both z faces
    lab[12:20, 10:18, 9:10] = 3               # a one-voxel plate
    lab[25:28, 0:2, 6:9] = 4                  # on the y = 0 face
    lab[18, 5, 17] = 1
    lab[18, 6, 17] = 3
    lab[19, 5, 17] = 4
    rng = np.random.default_rng(2)
    data = (lab * 40 + rng.normal(0, 3, shape)).astype(np.float32)
    vol = Volume(data, (1.0, 1.2, 0.9), np.diag([1.0, 1.2, 0.9, 1.0]))
    return vol, labels_from_array(lab, affine=vol.affine, spacing=(1.0, 1.2, 0.9))


def render_pair(r, cam, lut, size=64, **kw):
    """(skip off, skip on) as (pixels, info counts, stats)."""
    out = []
    for skip in (False, True):
        fbo = r.ctx.simple_framebuffer((size, size))
        try:
            fbo.use()
            fbo.clear()
            stats = r.render(fbo, (0, 0, size, size), cam, lut, RenderSettings(skip=skip, **kw))
            out.append((np.frombuffer(fbo.read(components=4), np.uint8).copy(), stats))
        finally:
            fbo.release()
    return out


def assert_exact(r, cam, lut, **kw):
    (off, s_off), (on, s_on) = render_pair(r, cam, lut, **kw)
    assert np.array_equal(on, off), kw
    assert s_on.samples_in_objects == s_off.samples_in_objects
    assert s_on.samples <= s_off.samples
    return s_off, s_on


@pytest.mark.parametrize("mode", ["nearest", "snap", "membership", "rgba", "baseline"])
def test_pictures_equal_at_the_volume_edges_with_a_clip_box_and_context(gl_ctx, mode):
    vol, labels = edge_scene()
    r = VolumeRenderer(gl_ctx)
    r.set_volume(vol, labels)
    r.measure_samples = True
    lut = flat_lut(labels, alpha=0.6)
    lut.update(int(labels.values[2]), mode="contour")   # normals at every sample
    try:
        assert r.skip_cell == 2
        for az, el in ((0, 0), (90, 0), (33, 61), (210, -40)):   # axis-aligned views graze the faces
            cam = camera_for(vol, azimuth=az, elevation=el)
            for shading in (False, True):
                assert_exact(r, cam, lut, mode=mode, shading=shading)
            assert_exact(r, cam, lut, mode=mode, clip_min=(0.1, 0.0, 0.3), clip_max=(0.83, 0.61, 1.0))
            if mode != "baseline":
                assert_exact(r, cam, lut, mode=mode, context=True, context_opacity=0.4)
    finally:
        r.release()


@pytest.mark.parametrize("cell", [1, 4, 8, 16])
def test_pictures_equal_with_every_cell_size(gl_ctx, cell):
    vol, labels = edge_scene()
    r = VolumeRenderer(gl_ctx, skip_cell=cell)
    r.set_volume(vol, labels)
    r.measure_samples = True
    lut = flat_lut(labels, alpha=0.6)
    try:
        assert r.skip_cell == cell
        for az, el in ((0, 0), (33, 61)):
            cam = camera_for(vol, azimuth=az, elevation=el)
            for mode in ("nearest", "membership", "rgba"):
                assert_exact(r, cam, lut, mode=mode, shading=True)
    finally:
        r.release()
    with pytest.raises(TagcastError, match="power of two"):
        VolumeRenderer(gl_ctx, skip_cell=3)


@pytest.mark.parametrize("mode", ["nearest", "membership"])
def test_hiding_and_showing_objects_and_editing_labels_keep_pictures_exact(gl_ctx, mode):
    vol, labels = edge_scene()
    r = VolumeRenderer(gl_ctx)
    r.set_volume(vol, labels)
    r.measure_samples = True
    lut = flat_lut(labels, alpha=0.5)
    cam = camera_for(vol, azimuth=40, elevation=25)
    values = [int(v) for v in labels.values[1:]]
    cells = r._cells
    try:
        for focus in (values, values[:1], values[2:], [values[1], values[3]], values):
            lut.set_focus(focus)
            assert_exact(r, cam, lut, mode=mode, shading=True)
        assert r._cells is cells                            # codes only: the cells were not rebuilt
        ids = labels.ids.copy()
        ids[20:26, 20:24, 2:8] = 2                          # paint an object into empty space
        edited = labels_from_array(ids, affine=labels.affine, spacing=labels.spacing)
        r.set_labels(edited, region=(slice(20, 26), slice(20, 24), slice(2, 8)))
        assert r._cells is cells
        fresh = SkipCells(ids, 2, n_ids=edited.n_ids)
        assert np.array_equal(cells.single, fresh.single) and np.array_equal(cells.keys, fresh.keys)
        lut.set_focus(values)
        assert_exact(r, cam, lut, mode=mode, shading=True)
    finally:
        r.release()


def sparse_scene(n=64):
    lab = np.zeros((n, n, n), np.uint8)
    zz, yy, xx = np.mgrid[:n, :n, :n]
    lab[(xx - 40) ** 2 + (yy - 30) ** 2 + (zz - 25) ** 2 < 81] = 1     # a ball
    lab[(abs(xx - 20) < 2) & (abs(yy - 40) < 12) & (abs(zz - 35) < 12)] = 2  # a thin slab
    data = (lab * 30.0).astype(np.float32)
    return Volume(data, (1.0, 1.0, 1.0), np.eye(4)), labels_from_array(lab, affine=np.eye(4), spacing=(1, 1, 1))


def test_fine_cells_take_far_fewer_samples_than_coarse_ones(gl_ctx):
    vol, labels = sparse_scene()
    lut = flat_lut(labels, alpha=0.3)
    cam = camera_for(vol, azimuth=30, elevation=20)
    counts = {}
    for cell in (16, None):
        r = VolumeRenderer(gl_ctx, skip_cell=cell)
        r.set_volume(vol, labels)
        r.measure_samples = True
        try:
            _, on = assert_exact(r, cam, lut, mode="membership", shading=False, size=96)
            counts[cell] = (on.samples, on.samples_in_objects)
        finally:
            r.release()
    (coarse, inside), (fine, inside_fine) = counts[16], counts[None]
    assert inside == inside_fine > 0
    assert fine < 0.5 * coarse
    assert fine / inside < 3.0           # samples track the samples inside visible objects


def test_real_ct_sample_ratio_every_object_and_bone_only(gl_ctx, totalseg_dir):
    from tagcast.io import load_labels, load_volume
    from tagcast.model.camera import OrbitCamera
    from tagcast.model.lut import LookupTable

    vol = load_volume(str(totalseg_dir / "example_ct_sm.nii.gz"))
    labels = load_labels(str(totalseg_dir / "example_seg.nii.gz"), like=vol)
    bones = [int(v) for v in labels.values[1:] if 25 <= v <= 50 or 69 <= v <= 116]
    r = VolumeRenderer(gl_ctx)
    r.set_volume(vol, labels)
    r.measure_samples = True
    try:
        for focus, bound in ((None, 6.0), (bones, 10.0)):   # targets 4× and 8×; generous bounds
            lut = LookupTable.for_values(labels.values)
            if focus:
                lut.set_focus(focus)
            cam = OrbitCamera.framing(vol.affine, vol.data.shape, azimuth=60)
            _, on = assert_exact(r, cam, lut, mode="membership", shading=False, size=128)
            assert on.samples / on.samples_in_objects < bound
    finally:
        r.release()


def test_distance_codes_on_the_cell_grid_keep_visible_codes():
    vol, labels = sparse_scene(32)
    sc = SkipCells(labels.ids, 2, n_ids=labels.n_ids)
    codes = sc.codes(np.array([False, True, True]))
    coded = with_empty_distance(codes)
    vis = (codes & 1) != 0
    assert np.array_equal(coded[vis], codes[vis])
    assert ((coded[~vis] >> 2) >= 1).all() and (coded[~vis] >> 2).max() >= 4


def test_skip_bench_old_brick_codes_draw_the_same_picture_with_more_samples(gl_ctx):
    from benchmarks.skip_bench import legacy_renderer

    vol, labels = sparse_scene(48)
    lut = flat_lut(labels, alpha=0.4)
    cam = camera_for(vol, azimuth=50, elevation=15)
    got = []
    for make in (legacy_renderer, VolumeRenderer):
        r = make(gl_ctx)
        r.set_volume(vol, labels)
        r.measure_samples = True
        try:
            got.append(assert_exact(r, cam, lut, mode="membership", shading=True)[1])
        finally:
            r.release()
    old, new = got
    assert old.samples_in_objects == new.samples_in_objects
    assert new.samples < 0.5 * old.samples


def test_baseline_skips_on_the_brick_grid_and_alternating_modes_stay_exact(gl_ctx):
    """The baseline's transfer-function visibility is known per brick, so it jumps on the brick
    grid (fine cells only cost it jumps); the tagged modes keep the fine cells on the same
    renderer, and switching back and forth keeps every picture exact."""
    vol, labels = edge_scene()
    r = VolumeRenderer(gl_ctx, brick_size=8)
    r.set_volume(vol, labels)
    r.measure_samples = True
    lut = flat_lut(labels, alpha=0.6)
    # clear below the value of label 2 (80), so most bricks are transparent to the baseline
    tf = [(0.0, 0, 0, 0, 0.0), (60.0, 0, 0, 0, 0.0), (100.0, 1.0, 0.6, 0.3, 0.4), (200.0, 1, 1, 1, 0.9)]
    try:
        assert r.skip_cell == 2
        for az, el in ((0, 0), (33, 61), (210, -40)):
            cam = camera_for(vol, azimuth=az, elevation=el)
            for mode in ("baseline", "membership", "baseline"):
                s_off, s_on = assert_exact(r, cam, lut, mode=mode, shading=True, transfer_function=tf)
                grid = cell_grid(vol.data.shape, 8 if mode == "baseline" else 2)
                assert tuple(r.textures.tex["bricks"].size) == tuple(int(g) for g in grid)
                if mode == "baseline":
                    assert s_on.samples < 0.8 * s_off.samples   # the transparent bricks were jumped
    finally:
        r.release()
