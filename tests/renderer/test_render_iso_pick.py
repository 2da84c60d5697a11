"""Issue 13's rendering bugs as pixels: ``iso`` is an opaque surface, and picking returns the
object the user sees (not the faintest one the ray meets first)."""

import numpy as np
import pytest

from tagcast.model.camera import OrbitCamera
from tagcast.model.labels import labels_from_array
from tagcast.model.lut import LookupTable, LutEntry
from tagcast.model.render_settings import RenderSettings
from tagcast.model.volume import Volume
from tagcast.renderer.renderer import OffscreenRenderer

N = 40
SIZE = (96, 96)


def shell_and_core(shell_value=1, core_value=2, r_out=16.0, r_in=12.0, r_core=7.0):
    """A hollow ball (``shell_value``, r_in..r_out voxels) around a solid core ball."""
    idx = np.stack(np.mgrid[:N, :N, :N], -1).astype(float)
    r = np.linalg.norm(idx - (N - 1) / 2, axis=-1)
    lab = np.zeros((N, N, N), np.int32)
    lab[(r >= r_in) & (r < r_out)] = shell_value
    lab[r < r_core] = core_value
    aff = np.eye(4)
    vol = Volume((lab * 10).astype(np.float32), (1.0, 1.0, 1.0), aff)
    return vol, labels_from_array(lab, affine=aff, spacing=(1.0, 1.0, 1.0))


@pytest.mark.parametrize("mode", ["nearest", "snap", "membership"])
def test_iso_surface_is_opaque_and_hides_what_is_behind(gl_ctx, mode):
    vol, labels = shell_and_core()
    lut = LookupTable()
    lut.set_entry(LutEntry(1, "liver", (1.0, 0.0, 0.0, 0.45), mode="iso"))   # the guide's liver
    lut.set_entry(LutEntry(2, "kidney", (0.0, 1.0, 0.0, 0.55)))              # dvr, behind it
    cam = OrbitCamera.framing(vol.affine, vol.data.shape)
    cam.zoom = 1.6
    st = RenderSettings(mode=mode, shading=False, background=(0, 0, 0, 1))
    with OffscreenRenderer(vol, labels, SIZE, ctx=gl_ctx) as off:
        img = off.frame(cam, lut, st).astype(int)
    centre = img[44:52, 44:52, :3].reshape(-1, 3)
    # full colour of the surface (not 0.45 of it, darkened over black) ...
    assert centre[:, 0].min() >= 250, centre[:, 0].min()
    # ... and nothing of the green core behind shows through
    assert centre[:, 1].max() <= 2, centre[:, 1].max()


def test_iso_with_a_ramp_is_opaque_where_the_ramp_starts(gl_ctx):
    vol, labels = shell_and_core()
    lut = LookupTable()
    lut.set_entry(LutEntry(1, "shell", (1.0, 0.0, 0.0, 0.3), mode="iso", ramp=(5.0, 20.0)))
    lut.set_entry(LutEntry(2, "core", (0.0, 1.0, 0.0, 0.55)))
    cam = OrbitCamera.framing(vol.affine, vol.data.shape)
    cam.zoom = 1.6
    with OffscreenRenderer(vol, labels, SIZE, ctx=gl_ctx) as off:
        img = off.frame(cam, lut, RenderSettings(mode="membership", shading=False)).astype(int)
    centre = img[44:52, 44:52, :3].reshape(-1, 3)
    assert centre[:, 0].min() >= 250 and centre[:, 1].max() <= 2


@pytest.mark.parametrize("mode", ["nearest", "snap", "membership", "rgba"])
def test_pick_returns_the_visible_object_not_the_faint_skin_in_front(gl_ctx, mode):
    vol, labels = shell_and_core()
    lut = LookupTable()
    lut.set_entry(LutEntry(1, "skin", (0.93, 0.76, 0.65, 0.03)))      # the demo's skin alpha
    lut.set_entry(LutEntry(2, "kidney", (0.8, 0.5, 0.22, 0.55)))
    cam = OrbitCamera.framing(vol.affine, vol.data.shape)
    cam.zoom = 1.6
    with OffscreenRenderer(vol, labels, SIZE, ctx=gl_ctx) as off:
        img = off.frame(cam, lut, RenderSettings(mode=mode, shading=False))
        centre = off.renderer.pick(SIZE[0] // 2, SIZE[1] // 2)
        rim = off.renderer.pick(SIZE[0] // 2, 14)        # through the shell alone, above the core
        corner = off.renderer.pick(1, 1)
    assert centre == 2
    assert img[14, SIZE[0] // 2, :3].max() > 0           # the rim ray does draw the skin
    assert rim == 1                                       # and there the skin is what is seen
    assert corner is None


def test_pick_prefers_the_opaque_front_object_over_a_bright_one_behind(gl_ctx):
    vol, labels = shell_and_core()
    lut = LookupTable()
    lut.set_entry(LutEntry(1, "liver", (0.62, 0.32, 0.19, 0.45), mode="iso"))
    lut.set_entry(LutEntry(2, "kidney", (0.8, 0.5, 0.22, 0.55)))
    cam = OrbitCamera.framing(vol.affine, vol.data.shape)
    cam.zoom = 1.6
    with OffscreenRenderer(vol, labels, SIZE, ctx=gl_ctx) as off:
        off.frame(cam, lut, RenderSettings(mode="membership", shading=False))
        assert off.renderer.pick(SIZE[0] // 2, SIZE[1] // 2) == 1
