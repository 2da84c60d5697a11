"""Membership normals computed in the shader (``normals_from="membership_computed"``, issue 19
item 3): no normals texture, the pictures those of exact normals.

The shader computes the 8 corner normals of the sampled cell from the 6³ IDs around it, in
float32, by the rule of tagcast.renderer.normals.  Its pictures are compared with the reference
PNGs of the 3-byte (RGB8) normals (tests/renderer/golden/normals_rgb8/, whose own quantisation
is ≤ 0.45° per component) — benchmarks/normals_oracle.py shows them identical to pictures with
exact float normals — and through the brick cache with the stored normals of the same level.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from PIL import Image

from tagcast.model.pyramid import volume_at_level
from tagcast.model.render_settings import RenderSettings
from tagcast.renderer.brick_cache import BrickGrid
from tagcast.renderer.renderer import OffscreenRenderer
from tagcast.renderer.virtual_bricks import VirtualBricks

from tests.renderer import test_normals_2byte as scenes
from tests.renderer.test_render_modes import camera_for, flat_lut, spheres
from tests.renderer.test_virtual_bricks import _fill

COMPUTED = "membership_computed"


def _within_one_step(img, want):
    """(share of ``want``'s object pixels within one 8-bit step of ``img``, max difference)."""
    d = np.abs(img.astype(int) - want.astype(int)).max(-1)
    lit = want[..., :3].max(-1) > 0
    return float((d[lit] <= 1).mean()), int(d.max()), float(lit.mean())


@pytest.mark.parametrize("name", sorted(scenes.CASES))
def test_computed_pictures_equal_the_3_byte_pictures_within_one_step(gl_ctx, name, request, monkeypatch):
    kind, settings = scenes.CASES[name]
    monkeypatch.setitem(scenes.CASES, name, (kind, dataclasses.replace(settings, normals_from=COMPUTED)))
    img = scenes._render(gl_ctx, name, request)
    want = np.asarray(Image.open(scenes.REF / f"{name}.png").convert("RGBA"))
    within, worst, lit = _within_one_step(img, want)
    assert lit > 0.05, "the scene rendered (nearly) empty"
    # measured 99.88-100 %, max 2: the 3-byte codes' own rounding; the stored 2-byte normals
    # give 98.4-99.2 % and max 29-76 (tests/renderer/test_normals_2byte.py)
    assert within >= 0.998, (name, within)
    assert worst <= 3, (name, worst)


@pytest.fixture(scope="module")
def sphere_scene():
    vol, labels = spheres(44)
    return vol, labels, flat_lut(labels, alpha=0.7), camera_for(vol, azimuth=30, elevation=20)


@pytest.mark.parametrize("mode", ["nearest", "snap", "membership"])
def test_computed_normals_are_the_stored_ones_but_for_their_codes(gl_ctx, sphere_scene, mode):
    """Stored (2-byte codes) and computed normals light the same surfaces alike: in every
    sampling mode, nearest included (the nearest voxel's own normal)."""
    vol, labels, lut, cam = sphere_scene
    stored = RenderSettings(mode=mode, shading=True, background=(0, 0, 0, 1))
    with OffscreenRenderer(vol, labels, (96, 80), ctx=gl_ctx) as off:
        a = off.frame(cam, lut, stored).copy()
        b = off.frame(cam, lut, dataclasses.replace(stored, normals_from=COMPUTED)).copy()
        assert "normals" in off.renderer.textures.tex
    within, _, lit = _within_one_step(b, a)
    assert lit > 0.05
    # measured 97.4 % (nearest: one normal per voxel, no blend) to 100 %: the codes' ≤ 0.8°,
    # magnified in specular highlights
    assert within >= 0.95, (mode, within)


def test_computed_normals_build_no_normals_texture(gl_ctx, sphere_scene):
    vol, labels, lut, cam = sphere_scene
    settings = RenderSettings(mode="membership", shading=True, normals_from=COMPUTED)
    with OffscreenRenderer(vol, labels, (64, 64), ctx=gl_ctx) as off:
        img = off.frame(cam, lut, settings)
        assert off.last_stats.normals_cpu_ms is None          # no normals pass ran
        tex = off.renderer.textures.tex.get("normals")
        assert tex is None or tex.size == (1, 1, 1)            # at most the 1-texel placeholder
    assert img[..., :3].any()


def test_through_the_brick_cache_a_coarse_level_lights_with_that_levels_normals(gl_ctx, sphere_scene):
    """Only level 2 resident: the computed normals are those of level 2's grid, as the stored
    normals of that level's bricks are (within their codes)."""
    vol, labels, lut, cam = sphere_scene
    levels = [volume_at_level(vol, labels, L) for L in range(3)]
    stored = RenderSettings(mode="membership", shading=True, background=(0, 0, 0, 1))
    with OffscreenRenderer(vol, labels, (96, 80), ctx=gl_ctx) as off:
        grid = BrickGrid(vol.data.shape, 16, 3)
        vb = VirtualBricks(gl_ctx, grid, 8 << 20, lo=off.renderer._range[0], hi=off.renderer._range[1],
                           ids_dtype=labels.ids.dtype)
        try:
            _fill(vb, levels, 2, pin=True)
            off.renderer.virtual = vb
            a = off.frame(cam, lut, stored).copy()
            b = off.frame(cam, lut, dataclasses.replace(stored, normals_from=COMPUTED)).copy()
            off.renderer.virtual = None
        finally:
            vb.release()
    within, _, lit = _within_one_step(b, a)
    assert lit > 0.05
    assert within >= 0.95, within


def test_one_picture_of_a_big_volume_computes_its_normals(tmp_path):
    """render's --normals auto: computed beyond 100 voxels a pixel (the normals pass would cost
    more than the shader's computation), stored below; the same picture as the explicit choice."""
    import nibabel as nib

    from tagcast.cli.main import main
    from tagcast.model.scene import normals_for_one_picture

    assert normals_for_one_picture((643, 461, 422), (512, 512)) == COMPUTED
    assert normals_for_one_picture((122, 101, 30), (512, 512)) == "membership"
    vol, labels = spheres(64)                       # 262 144 voxels: 113 a pixel at 48 x 48
    for name, arr in (("v.nii", vol.data.astype(np.int16)), ("l.nii", labels.original().astype(np.uint8))):
        nib.save(nib.Nifti1Image(arr, np.eye(4)), str(tmp_path / name))
    base = ["render", str(tmp_path / "v.nii"), "--labels", str(tmp_path / "l.nii"), "--size", "48x48",
            "--mode", "membership", "--force"]
    for choice in ("auto", "computed", "stored"):
        assert main(base + ["-o", str(tmp_path / f"{choice}.png"), "--normals", choice]) == 0
    auto, computed, stored = (np.asarray(Image.open(tmp_path / f"{c}.png")) for c in ("auto", "computed", "stored"))
    assert np.array_equal(auto, computed)
    assert not np.array_equal(computed, stored)   # (the codes show: auto is not the stored path)
    assert auto[..., :3].any()
    within, _, _ = _within_one_step(auto, stored)
    assert within >= 0.95
