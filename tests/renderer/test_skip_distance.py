"""Hierarchical empty-space skipping: distance-coded bricks and cells, exact pictures, LUT edits."""

from __future__ import annotations

import numpy as np

from tagcast.model.labels import labels_from_array
from tagcast.model.render_settings import RenderSettings
from tagcast.model.volume import Volume
from tagcast.renderer.bricks import BrickOccupancy, with_empty_distance
from tagcast.renderer.renderer import VolumeRenderer

from tests.renderer.test_render_modes import camera_for, flat_lut


def test_distance_codes():
    codes = np.zeros((7, 1, 1), np.uint32)
    codes[3] = 1 | (5 << 2)                       # visible, single ID 5
    out = with_empty_distance(codes).ravel()
    assert out[3] == codes[3, 0, 0]                # visible codes unchanged
    assert (out[[0, 1, 2, 4, 5, 6]] >> 2).tolist() == [3, 2, 1, 1, 2, 3]
    assert not (out[[0, 1, 2, 4, 5, 6]] & 1).any()
    none = with_empty_distance(np.zeros((2, 3, 4), np.uint32))
    assert ((none >> 2) >= 5).all() and not (none & 1).any()


def _scene():
    n = 48
    lab = np.zeros((n, n, n), np.uint8)
    lab[30:36, 10:14, 20:40] = 1                  # two small objects in a big empty volume
    lab[8:11, 30:44, 5:9] = 2
    rng = np.random.default_rng(1)
    data = (lab * 50 + rng.normal(0, 3, lab.shape)).astype(np.float32)
    vol = Volume(data, (1.0, 1.0, 1.0), np.eye(4))
    return vol, labels_from_array(lab, affine=np.eye(4), spacing=(1, 1, 1))


def _frame(r, fbo, cam, lut, **kw):
    fbo.use()
    fbo.clear()
    stats = r.render(fbo, (0, 0, 64, 64), cam, lut, RenderSettings(**kw))
    return np.frombuffer(fbo.read(components=4), np.uint8).copy(), stats


def test_skip_is_exact_and_hiding_updates_the_distances_without_a_rebuild(gl_ctx):
    vol, labels = _scene()
    r = VolumeRenderer(gl_ctx, brick_size=4)
    r.set_volume(vol, labels)
    r.measure_samples = True
    fbo = gl_ctx.simple_framebuffer((64, 64))
    lut = flat_lut(labels, alpha=0.5)
    occupancy = r._occupancy
    try:
        for az in (0, 37, 100):
            cam = camera_for(vol, azimuth=az, elevation=25)
            # the baseline first: it skips on the brick grid, the tagged modes on the cells
            for mode in ("baseline", "nearest", "membership"):
                on, s_on = _frame(r, fbo, cam, lut, mode=mode, skip=True, shading=mode != "baseline")
                off, _ = _frame(r, fbo, cam, lut, mode=mode, skip=False, shading=mode != "baseline")
                assert np.array_equal(on, off), (az, mode)
                if mode != "baseline":        # the shader reads the distance codes as empty
                    assert s_on.skipped_fraction > 0.5
        codes = r.textures._last["bricks"]                         # per skip cell
        empty = (codes & 1) == 0
        assert (codes[empty] >> 2).max() >= 4                      # far jumps are available
        lut.set_focus([int(labels.values[1])])                     # hide object 2
        cam = camera_for(vol, azimuth=37, elevation=25)
        on, _ = _frame(r, fbo, cam, lut, mode="membership", skip=True)
        off, _ = _frame(r, fbo, cam, lut, mode="membership", skip=False)
        assert np.array_equal(on, off)
        assert r._occupancy is occupancy                           # no rebuild, codes only
        after = r.textures._last["bricks"]
        # hiding an object empties cells: distances can only grow, and some did
        assert ((after & 1) == 0)[empty].all() and (after[empty] >> 2 >= codes[empty] >> 2).all()
        assert ((after & 1) == 0).sum() > empty.sum()
    finally:
        fbo.release()
        r.release()


def test_occupancy_codes_still_mark_the_visible_bricks():
    vol, labels = _scene()
    occ = BrickOccupancy(labels.ids, 4, n_ids=labels.n_ids)
    codes = with_empty_distance(occ.codes(np.array([False, True, True])))
    assert np.array_equal((codes & 1) != 0, occ.visibility(np.array([False, True, True])) == 1)
