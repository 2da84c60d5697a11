"""Membership normals in 2 bytes per voxel (issue 19, item 3): the pictures stay those of the
3-byte normals within one code step.

The reference PNGs in tests/renderer/golden/normals_rgb8/ were rendered with the 3-byte (RGB8,
``n · 127 + 128`` per component) normals by the commit before the 2-byte encoding; they are
shaded scenes whose colour comes from the normals: three touching spheres in membership and
snap, an iso and a contour object, and TotalSegmentator's real CT organs (when the shared data
is there).  ``TAGCAST_UPDATE_NORMALS_REF=1`` rewrites them (only meaningful on the 3-byte code).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tagcast.model.lut import LutEntry
from tagcast.model.render_settings import RenderSettings
from tagcast.renderer.renderer import render_image

from tests.renderer.test_render_modes import camera_for, flat_lut, spheres

REF = Path(__file__).parent / "golden" / "normals_rgb8"
SIZE = (128, 128)


def _spheres(kind):
    vol, labels = spheres(48)
    lut = flat_lut(labels, alpha=1.0)
    if kind == "modes":
        v = [int(x) for x in labels.values[1:]]
        lut.set_entry(LutEntry(v[0], "iso", (1.0, 0.8, 0.6, 1.0), mode="iso"))
        lut.set_entry(LutEntry(v[1], "contour", (0.2, 1.0, 0.3, 0.8), mode="contour"))
    return vol, labels, lut, camera_for(vol, azimuth=35, elevation=20)


def _organs(totalseg_dir):
    from tagcast.io import load_labels, load_volume
    from tagcast.model.lut_presets import totalseg_lut

    vol = load_volume(totalseg_dir / "example_ct_sm.nii.gz")
    labels = load_labels(totalseg_dir / "example_seg.nii.gz", like=vol)
    lut = totalseg_lut(labels.values)
    return vol, labels, lut, camera_for(vol, azimuth=20, elevation=10)


CASES = {
    "spheres_membership": ("spheres", RenderSettings(mode="membership", shading=True)),
    "spheres_snap": ("spheres", RenderSettings(mode="snap", shading=True)),
    "spheres_iso_contour": ("modes", RenderSettings(mode="membership", shading=True)),
    "organs_membership": ("organs", RenderSettings(mode="membership", shading=True)),
}


def _render(gl_ctx, name, request):
    kind, settings = CASES[name]
    if kind == "organs":
        scene = _organs(request.getfixturevalue("totalseg_dir"))
    else:
        scene = _spheres(kind)
    vol, labels, lut, cam = scene
    return render_image(vol, labels, lut, cam, settings, SIZE, ctx=gl_ctx)


@pytest.mark.parametrize("name", sorted(CASES))
def test_pictures_equal_the_3_byte_normals_within_one_code_step(gl_ctx, name, request):
    img = _render(gl_ctx, name, request)
    path = REF / f"{name}.png"
    if os.environ.get("TAGCAST_UPDATE_NORMALS_REF") == "1":
        Image.fromarray(img, "RGBA").save(path)
    want = np.asarray(Image.open(path).convert("RGBA")).astype(int)
    diff = np.abs(img.astype(int) - want)
    lit = want[..., :3].max(axis=-1) > 0
    assert lit.mean() > 0.05, "the scene rendered (nearly) empty"
    per_pixel = diff.max(axis=-1)
    within = float((per_pixel[lit] <= 1).mean())
    print(f"{name}: {100 * within:.2f} % of the object's pixels within one code step, "
          f"{int((per_pixel > 8).sum())} more than 8 off, max {per_pixel.max()}, mean {diff.mean():.3f}")
    # ≥ 97.5 % of the object's pixels within one code step (measured 98.4-99.2 %: the others off
    # by 2-5 levels in specular highlights, where the exponent magnifies the ≤ 0.8° error) ...
    assert within >= 0.975, (name, within)
    # ... and a handful of silhouette pixels whose normal is perpendicular to the view: any
    # change of it (float rounding too) may turn it to the other side (measured 1-2 a picture)
    assert (per_pixel > 8).sum() <= 4, (name, int((per_pixel > 8).sum()))
    assert diff.mean() < 0.06
