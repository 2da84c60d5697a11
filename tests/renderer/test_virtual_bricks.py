"""Drawing through the brick cache (VIRTUAL_BRICKS): with every brick resident at level 0 the
picture is the whole-volume render's, pixel for pixel; with only a coarse level resident every ID
drawn is one the labels hold; the atlases keep to the budget."""

import numpy as np
import pytest

from tagcast.model.pyramid import volume_at_level
from tagcast.model.render_settings import RenderSettings
from tagcast.renderer.brick_cache import BrickGrid, brick_block
from tagcast.renderer.normals import membership_normals
from tagcast.renderer.renderer import OffscreenRenderer
from tagcast.renderer.virtual_bricks import VirtualBricks

from tests.renderer.test_render_modes import camera_for, flat_lut, spheres

BRICK = 16
N = 44              # not a multiple of the brick: partial bricks on every face


@pytest.fixture(scope="module")
def scene():
    vol, labels = spheres(N)
    return vol, labels, flat_lut(labels, alpha=0.7), camera_for(vol, azimuth=30, elevation=20)


def _levels(vol, labels, n_levels):
    return [volume_at_level(vol, labels, L) for L in range(n_levels)]


def _fill(vb, levels, level, *, pin=False):
    """Every brick of ``level`` into the cache: intensity, IDs and normals of that level."""
    v, lab = levels[level]
    normals = membership_normals(lab.ids)
    gx, gy, gz = vb.grid.grid(level)
    for i in range(gx):
        for j in range(gy):
            for k in range(gz):
                key = (level, i, j, k)
                vb.put(key, brick_block(v.data, vb.grid, key), brick_block(lab.ids, vb.grid, key),
                       brick_block(normals, vb.grid, key), pin=pin)
    vb.sync()


def _render(off, cam, lut, settings):
    return off.frame(cam, lut, settings).copy()


SETTINGS = [RenderSettings(mode=m, shading=s, background=(0, 0, 0, 1))
            for m in ("nearest", "snap", "membership") for s in (False, True)]
# membership normals computed in the shader from the IDs the atlas holds (no normals channel read)
SETTINGS += [RenderSettings(mode=m, shading=True, background=(0, 0, 0, 1), normals_from="membership_computed")
             for m in ("nearest", "membership")]


def _settings_id(s):
    return f"{s.mode}-{'shaded' if s.shading else 'flat'}" + ("-computed" if s.normals_from != "membership" else "")


@pytest.mark.parametrize("settings", SETTINGS, ids=_settings_id)
def test_every_brick_at_level_0_draws_the_full_resolution_picture(gl_ctx, scene, settings):
    vol, labels, lut, cam = scene
    levels = _levels(vol, labels, 3)
    with OffscreenRenderer(vol, labels, (96, 80), ctx=gl_ctx) as off:
        full = _render(off, cam, lut, settings)
        grid = BrickGrid(vol.data.shape, BRICK, 3)
        vb = VirtualBricks(gl_ctx, grid, 8 << 20, lo=off.renderer._range[0], hi=off.renderer._range[1],
                           ids_dtype=labels.ids.dtype)
        try:
            _fill(vb, levels, 2, pin=True)        # the fallback first, as the viewer does
            _fill(vb, levels, 0)
            assert (vb.page.level_map() == 0).all()
            off.renderer.virtual = vb
            virtual = _render(off, cam, lut, settings)
            off.renderer.virtual = None
        finally:
            vb.release()
    assert full[..., :3].any()
    assert np.array_equal(virtual, full)


def test_the_baseline_through_the_atlas_matches_within_one_code_step(gl_ctx, scene):
    # trilinear intensity reads the atlas (its apron) at other normalised coordinates than the
    # whole texture: equal up to the filter's rounding
    vol, labels, lut, cam = scene
    settings = RenderSettings(mode="baseline", shading=False, background=(0, 0, 0, 1))
    with OffscreenRenderer(vol, labels, (96, 80), ctx=gl_ctx) as off:
        full = _render(off, cam, lut, settings)
        vb = VirtualBricks(gl_ctx, BrickGrid(vol.data.shape, BRICK, 1), 8 << 20,
                           lo=off.renderer._range[0], hi=off.renderer._range[1], ids_dtype=labels.ids.dtype)
        try:
            _fill(vb, _levels(vol, labels, 1), 0)
            off.renderer.virtual = vb
            virtual = _render(off, cam, lut, settings)
            off.renderer.virtual = None
        finally:
            vb.release()
    assert full[..., :3].any()
    assert np.abs(virtual.astype(int) - full.astype(int)).max() <= 1


def _colours_of(lut, labels):
    return {tuple(int(round(c * 255)) for c in lut.entries[int(v)].rgba[:3]) for v in labels.values[1:]}


@pytest.mark.parametrize("mode", ["nearest", "snap", "membership"])
def test_a_coarse_level_alone_draws_only_ids_the_labels_hold(gl_ctx, scene, mode):
    vol, labels, _, cam = scene
    lut = flat_lut(labels, alpha=1.0)          # opaque: every pixel shows one object's colour
    settings = RenderSettings(mode=mode, shading=False, background=(0, 0, 0, 1))
    levels = _levels(vol, labels, 3)
    with OffscreenRenderer(vol, labels, (96, 80), ctx=gl_ctx) as off:
        full = _render(off, cam, lut, settings)
        vb = VirtualBricks(gl_ctx, BrickGrid(vol.data.shape, BRICK, 3), 8 << 20,
                           lo=off.renderer._range[0], hi=off.renderer._range[1], ids_dtype=labels.ids.dtype)
        try:
            _fill(vb, levels, 2, pin=True)
            _fill(vb, levels, 1)
            # one level-0 brick resident too: a mix of levels on screen
            key = (0, 1, 1, 1)
            v0, l0 = levels[0]
            vb.put(key, brick_block(v0.data, vb.grid, key), brick_block(l0.ids, vb.grid, key),
                   brick_block(membership_normals(l0.ids), vb.grid, key))
            vb.sync()
            assert sorted(np.unique(vb.page.level_map()).tolist()) == [0, 1]
            off.renderer.virtual = vb
            mixed = _render(off, cam, lut, settings)
            off.renderer.virtual = None
        finally:
            vb.release()
    pix = {tuple(int(c) for c in p) for p in mixed[..., :3].reshape(-1, 3)}
    allowed = _colours_of(lut, labels) | {(0, 0, 0)}
    assert pix <= allowed, pix - allowed             # no foreign IDs: no colour of no object
    assert len(pix) > 2
    assert not np.array_equal(mixed, full)          # it is the coarse level that is drawn


def test_the_atlases_keep_to_the_budget_and_count_their_uploads(gl_ctx, scene):
    vol, labels, _, _ = scene
    grid = BrickGrid(vol.data.shape, BRICK, 3)
    budget = 1 << 20
    vb = VirtualBricks(gl_ctx, grid, budget, ids_dtype=np.uint8)
    try:
        assert vb.gpu_bytes() <= budget
        assert vb.n_slots >= 2
        before = vb.uploaded_bytes
        levels = _levels(vol, labels, 3)
        _fill(vb, levels, 2, pin=True)
        per_brick = (BRICK + 2) ** 3 * (2 + 1 + 2)
        assert vb.uploaded_bytes - before >= per_brick
        # more bricks than slots: the least recently used level-0 bricks give way, the pinned stays
        for i in range(3):
            for j in range(3):
                for k in range(3):
                    key = (0, i, j, k)
                    v0, l0 = levels[0]
                    vb.put(key, brick_block(v0.data, grid, key), brick_block(l0.ids, grid, key),
                           brick_block(np.zeros(l0.ids.shape + (2,), np.uint8), grid, key))
        assert len(vb.cache) <= vb.n_slots - 1
        assert (2, 0, 0, 0) in vb.cache
        vb.sync()
        lv = vb.page.level_map()
        assert set(np.unique(lv).tolist()) <= {0, 2}
        assert (lv == 0).sum() == sum(1 for k in vb.cache.resident() if k[0] == 0)
    finally:
        vb.release()


def _texture_bytes(vb):
    """GPU bytes of the textures as allocated (size × components × bytes per component)."""
    per = {"nu2": 2, "u1": 1, "u2": 2, "f1": 1, "i4": 4, "u4": 4}
    return sum(int(np.prod(t.size)) * t.components * per[str(t.dtype)] for t in vb.tex.values())


def test_the_atlases_grow_as_bricks_arrive_within_the_budget(gl_ctx, scene):
    vol, labels, _, _ = scene
    grid = BrickGrid(vol.data.shape, BRICK, 3)
    budget = 8 << 20
    vb = VirtualBricks(gl_ctx, grid, budget, ids_dtype=labels.ids.dtype)
    try:
        sx, sy, sz = vb.layout
        assert vb.layers == 1 and sz > 1                  # one layer of slots to start with
        assert vb.gpu_bytes() == _texture_bytes(vb) < vb.max_gpu_bytes() <= budget
        levels = _levels(vol, labels, 3)
        _fill(vb, levels, 2, pin=True)
        _fill(vb, levels, 0)
        used = len(vb.cache) + 1                          # + slot 0, the zeros
        assert vb.growths >= 2
        # grown by doubling, only as far as the bricks needed: less than twice their layers
        assert used <= vb.allocated_slots() < 2 * used + sx * sy
        assert vb.gpu_bytes() == _texture_bytes(vb) < vb.max_gpu_bytes() <= budget
    finally:
        vb.release()


@pytest.mark.parametrize("copy", ["gpu", "read-back"])
def test_a_growth_keeps_every_brick_in_its_place(gl_ctx, scene, copy, monkeypatch):
    vol, labels, lut, cam = scene
    settings = RenderSettings(mode="membership", shading=True, background=(0, 0, 0, 1))
    levels = _levels(vol, labels, 3)
    with OffscreenRenderer(vol, labels, (96, 80), ctx=gl_ctx) as off:
        vb = VirtualBricks(gl_ctx, BrickGrid(vol.data.shape, BRICK, 3), 8 << 20,
                           lo=off.renderer._range[0], hi=off.renderer._range[1], ids_dtype=labels.ids.dtype)
        try:
            _fill(vb, levels, 2, pin=True)
            _fill(vb, levels, 1)
            off.renderer.virtual = vb
            before = _render(off, cam, lut, settings)
            if copy == "read-back":                       # no GL 4.3 copy: through the CPU
                import OpenGL.GL

                def refuse(*_):
                    raise RuntimeError("no glCopyImageSubData here")
                monkeypatch.setattr(OpenGL.GL, "glCopyImageSubData", refuse)
            layers, growths = vb.layers, vb.growths
            vb._ensure_layers(vb.layout[2])
            assert vb.layers > layers and vb.growths == growths + 1
            after = _render(off, cam, lut, settings)
            off.renderer.virtual = None
        finally:
            vb.release()
    assert before[..., :3].any()
    assert np.array_equal(after, before)
