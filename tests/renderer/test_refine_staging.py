"""The staged upload behind the refinement's switch of level (VolumeRenderer.stage_volume):
filled slab by slab over several steps while the old textures keep drawing, it ends with the
textures, tables and pixels of a one-shot set_volume; each step keeps to its time slice."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tagcast.errors import TagcastError
from tagcast.model.camera import OrbitCamera
from tagcast.model.labels import labels_from_array
from tagcast.model.lut import LookupTable
from tagcast.model.render_settings import RenderSettings
from tagcast.model.volume import Volume
from tagcast.renderer import textures as textures_mod
from tagcast.renderer.renderer import OffscreenRenderer

SIZE = (64, 64)


def _scene(shape, seed=0):
    rng = np.random.default_rng(seed)
    x, y, z = np.meshgrid(*[np.linspace(-1, 1, n) for n in shape], indexing="ij")
    lab = np.zeros(shape, np.uint8)
    lab[x ** 2 + y ** 2 + z ** 2 < 0.5] = 4
    lab[(x - 0.4) ** 2 + y ** 2 < 0.03] = 7
    data = (lab * 150 + rng.normal(0, 20, shape)).astype(np.float32)
    aff = np.eye(4)
    return Volume(data, (1.0, 1.0, 1.0), aff), labels_from_array(lab, affine=aff, spacing=(1, 1, 1))


def _texels(tex):
    return np.frombuffer(tex.read(alignment=1), np.uint8)


def _frame(off, vol, labels, *, shading=True):
    cam = OrbitCamera.framing(vol.affine, vol.data.shape)
    lut = LookupTable.for_values(labels.values[1:])
    return off.frame(cam, lut, RenderSettings(mode="membership", shading=shading))


@pytest.mark.parametrize("zero_normals", [False, True])
def test_a_staged_upload_equals_a_one_shot_upload(gl_ctx, monkeypatch, zero_normals):
    monkeypatch.setattr(textures_mod, "STAGE_SLAB_VOXELS", 40 * 36 * 3)   # ~10 slabs a texture
    old_vol, old_lab = _scene((20, 18, 16), seed=1)
    vol, labels = _scene((40, 36, 30))
    with OffscreenRenderer(vol, labels, SIZE, ctx=gl_ctx) as fresh, \
            OffscreenRenderer(old_vol, old_lab, SIZE, ctx=gl_ctx) as off:
        before = _frame(off, old_vol, old_lab)
        old_bytes = off.renderer.textures.gpu_bytes()
        staged = off.renderer.stage_volume(vol, labels, zero_normals=zero_normals)
        steps = 0
        while not staged.step(0.0):           # a zero slice: one slab a step
            steps += 1
            # the old level still draws, unchanged, and the GPU holds both sets meanwhile
            assert np.array_equal(_frame(off, old_vol, old_lab), before)
            assert off.renderer.volume is old_vol
            assert off.renderer.textures.gpu_bytes() > old_bytes
        assert steps >= 10
        staged.commit()
        r, f = off.renderer, fresh.renderer
        assert r.volume is vol and r.labels is labels and not r.textures.staged
        for name in ("intensity", "ids"):
            assert np.array_equal(_texels(r.textures.tex[name]), _texels(f.textures.tex[name])), name
        assert r._range == f._range and r.skip_cell == f.skip_cell
        assert np.array_equal(r._occupancy.bricks, f._occupancy.bricks)
        assert np.array_equal(r._occupancy.ids, f._occupancy.ids)
        assert np.array_equal(r._cells.single, f._cells.single)
        if zero_normals:   # the all-zero normal texture, to be patched region by region
            assert r._normals_dirty is False and not _texels(r.textures.tex["normals"]).any()
            assert np.array_equal(_frame(off, vol, labels, shading=False),
                                  _frame(fresh, vol, labels, shading=False))
        else:              # normals rebuilt from the labels on the first shaded frame, as fresh
            assert np.array_equal(_frame(off, vol, labels), _frame(fresh, vol, labels))
        assert r.textures.gpu_bytes(("intensity", "ids")) == f.textures.gpu_bytes(("intensity", "ids"))


def test_each_step_keeps_to_its_slice(gl_ctx, monkeypatch):
    """A step writes slabs until its time slice is spent, then returns.  The clock is a fake
    that advances one unit per reading, so the split is checked by counting slabs (no timing on
    a shared machine): a step of 4 units writes at most 4 slabs, at least one, and the steps together
    write every slab once."""
    monkeypatch.setattr(textures_mod, "STAGE_SLAB_VOXELS", 36 * 30 * 2)   # 2 x-planes' worth
    ticks = itertools.count()
    monkeypatch.setattr(textures_mod, "clock", lambda: float(next(ticks)))   # whole "seconds": exact
    vol, labels = _scene((40, 36, 30))
    small_vol, small_lab = _scene((16, 16, 16))
    with OffscreenRenderer(small_vol, small_lab, SIZE, ctx=gl_ctx) as off:
        staged = off.renderer.stage_volume(vol, labels)
        total = left = staged.slabs_left
        written, done = [], False
        while not done:
            done = staged.step(4000.0)
            written.append(left - staged.slabs_left)
            left = staged.slabs_left
        staged.commit()
        assert off.renderer.volume is vol
    # the C-ordered arrays are cut across x, in boxes MIN_ROW_TEXELS (here: all 40) planes wide
    assert total == 2 * len(textures_mod.upload_slabs(vol.data, 36 * 30 * 2)) > 20
    assert sum(written) == total
    # the last step may only build the tables (occupancy, skip cells): no slab left to write
    assert all(1 <= w <= 4 for w in written[:-1]) and 0 <= written[-1] <= 4, str(written)
    assert len(written) >= total // 4 and written.count(4) >= len(written) - 3, written   # short: a texture's last


def test_commit_before_the_last_slab_is_refused_and_discard_frees_the_textures(gl_ctx, monkeypatch):
    monkeypatch.setattr(textures_mod, "STAGE_SLAB_VOXELS", 1000)
    vol, labels = _scene((30, 30, 20))
    small_vol, small_lab = _scene((16, 16, 16))
    with OffscreenRenderer(small_vol, small_lab, SIZE, ctx=gl_ctx) as off:
        held = off.renderer.textures.gpu_bytes()
        staged = off.renderer.stage_volume(vol, labels)
        staged.step(0.0)
        with pytest.raises(TagcastError, match="not complete"):
            staged.commit()
        staged.discard()
        assert off.renderer.textures.gpu_bytes() == held and off.renderer.volume is small_vol
        bad = Volume(np.full((8, 8, 8), np.nan, np.float32), (1, 1, 1), np.eye(4))
        with pytest.raises(TagcastError, match="NaN"):
            off.renderer.stage_volume(bad)
