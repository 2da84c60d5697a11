"""GPU budget: the finest level that fits, counted on the real GL textures; level 0 unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from tagcast.errors import TagcastError
from tagcast.model.render_settings import RenderSettings
from tagcast.renderer.budget import budget_bytes, default_budget_bytes, is_software_renderer
from tagcast.model.pyramid import fit_level, fit_to_budget, level_shape, texture_bytes
from tagcast.renderer.renderer import OffscreenRenderer

from tests.renderer.test_render_modes import camera_for, flat_lut, spheres


def test_fit_level_picks_the_finest_that_fits():
    shape = (100, 80, 60)
    full = texture_bytes(shape, ids_dtype=np.uint8, normals=True)
    assert full == 100 * 80 * 60 * 5          # R16 + R8UI + RG8 (octahedral normals)
    assert fit_level(shape, full, ids_dtype=np.uint8, normals=True) == 0
    assert fit_level(shape, full - 1, ids_dtype=np.uint8, normals=True) == 1
    assert fit_level(shape, full, max_3d=64) == 1            # the GL axis limit counts too
    with pytest.raises(TagcastError, match="raise --gpu-budget"):
        fit_level(shape, 1)


@pytest.mark.parametrize("budget_kb", [60, 200, 10_000])
def test_the_textures_of_the_chosen_level_stay_within_the_budget(gl_ctx, budget_kb):
    vol, labels = spheres(40)
    budget = budget_kb * 1024
    lvol, llab, info = fit_to_budget(vol, labels, budget_bytes=budget, normals=True)
    assert tuple(info["level_shape"]) == level_shape(vol.data.shape, info["level"])
    settings = RenderSettings(mode="membership", shading=True)
    with OffscreenRenderer(lvol, llab, (48, 48), ctx=gl_ctx) as off:
        img = off.frame(camera_for(lvol), flat_lut(llab), settings)
        used = off.renderer.textures.gpu_bytes(("intensity", "ids", "normals"))
    assert used <= budget                                     # GL memory counted, not estimated
    assert img[..., :3].any()
    if budget_kb == 10_000:
        assert info["level"] == 0 and lvol is vol and llab is labels


def test_budget_option_and_default(gl_ctx):
    assert budget_bytes(gl_ctx, 1.5) == int(1.5 * 2 ** 20)
    with pytest.raises(TagcastError, match="--gpu-budget"):
        budget_bytes(gl_ctx, 0)
    assert default_budget_bytes(gl_ctx) > 0
    assert is_software_renderer(gl_ctx) == ("llvmpipe" in gl_ctx.info["GL_RENDERER"].lower())


def test_a_software_rasteriser_gets_a_quarter_of_free_ram_capped_for_multiscale(monkeypatch):
    from tagcast.renderer import budget

    class Soft:
        info = {"GL_RENDERER": "llvmpipe (LLVM 15.0.6, 256 bits)"}

    monkeypatch.setattr(budget, "available_ram_bytes", lambda: 64 << 30)
    assert default_budget_bytes(Soft()) == 16 << 30                     # a single-resolution file
    assert default_budget_bytes(Soft(), multiscale=True) == budget.SOFTWARE_CAP_BYTES
    assert default_budget_bytes(None, multiscale=True) == budget.SOFTWARE_CAP_BYTES
    monkeypatch.setattr(budget, "available_ram_bytes", lambda: 2 << 30)
    assert default_budget_bytes(Soft(), multiscale=True) == 512 << 20   # a small machine: the share
    assert budget_bytes(Soft(), 4000, multiscale=True) == 4000 * 2 ** 20   # --gpu-budget overrides
