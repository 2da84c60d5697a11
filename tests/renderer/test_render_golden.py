"""Golden images: small reference pictures of fixed scenes, compared with a tolerance.

The PNGs in tests/renderer/golden/ were rendered by this renderer on Mesa llvmpipe.  A change that
moves more than 1 % of the pixels by more than 8 levels (or the mean by more than 1 level) fails;
that absorbs driver rounding but not a changed sampling rule, compositing order or lighting.
After an intended change of the pictures, regenerate them with
``TAGCAST_UPDATE_GOLDEN=1 python3 -m pytest tests/renderer/test_render_golden.py`` and look at them.
"""

import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tagcast.model.lut import LutEntry
from tagcast.renderer.renderer import render_image
from tagcast.model.render_settings import RenderSettings

from tests.renderer.test_render_modes import camera_for, flat_lut, spheres

GOLDEN = Path(__file__).parent / "golden"


def _scene(kind):
    vol, labels = spheres(40)
    lut = flat_lut(labels, alpha=0.6)
    cam = camera_for(vol, azimuth=35, elevation=20)
    v = [int(x) for x in labels.values[1:]]
    if kind == "modes":
        lut.set_entry(LutEntry(v[0], "iso", (1.0, 0.3, 0.2, 1.0), mode="iso"))
        lut.set_entry(LutEntry(v[1], "contour", (0.2, 1.0, 0.3, 0.8), mode="contour"))
        lut.set_entry(LutEntry(v[2], "mip", (0.3, 0.5, 1.0, 1.0), mode="mip"))
    return vol, labels, lut, cam


CASES = {
    "snap_shaded": ("plain", RenderSettings(mode="snap")),
    "membership_flat": ("plain", RenderSettings(mode="membership", shading=False)),
    "nearest_context": ("plain", RenderSettings(mode="nearest", context=True, context_opacity=0.1)),
    "rgba": ("plain", RenderSettings(mode="rgba", shading=False)),
    "baseline": ("plain", RenderSettings(mode="baseline")),
    "object_modes": ("modes", RenderSettings(mode="membership")),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_matches_golden(gl_ctx, name):
    kind, settings = CASES[name]
    vol, labels, lut, cam = _scene(kind)
    img = render_image(vol, labels, lut, cam, settings, (96, 96), ctx=gl_ctx)
    path = GOLDEN / f"{name}.png"
    if os.environ.get("TAGCAST_UPDATE_GOLDEN") == "1":
        Image.fromarray(img, "RGBA").save(path)
    if not path.exists():
        pytest.fail(f"{path} is missing; create it with TAGCAST_UPDATE_GOLDEN=1")
    want = np.asarray(Image.open(path).convert("RGBA")).astype(int)
    diff = np.abs(img.astype(int) - want)
    assert img[..., :3].max() > 40, "the scene rendered empty"
    assert diff.mean() <= 1.0, f"mean difference {diff.mean():.2f}"
    assert (diff.max(-1) > 8).mean() <= 0.01, f"{(diff.max(-1) > 8).mean():.2%} of pixels moved"
