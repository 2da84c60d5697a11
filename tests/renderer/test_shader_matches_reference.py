"""The raymarch shader classifies exactly like the CPU reference (app.sampling_reference).

Method: a random 2D label map is extruded along the viewing axis, so every sample of a pixel's
ray has the same classification and the first hit does not depend on where the step grid lies.
An orthographic camera looks exactly down that axis (superior view: down z; left view: down x),
shading is off and every object has alpha 1 in ``dvr`` mode (a sparse map is also drawn with
ID-based brick skipping on, which must not change a single classification), so each pixel shows exactly the LUT
colour of the ID the rule gives at the pixel centre's (x, y) — or the background for ID 0.  The
pixel centres are mapped back to voxel coordinates through the camera's own matrices and the
reference is evaluated there.

Points whose decision lies within 1e-3 of a tie (``decision_margin``) are left out: the shader
works in float32 and its ray origin is interpolated across the viewport, so it may round the
other way there; everywhere else both must agree exactly.  The test reports how many it left out
and requires that most points are compared.
"""

from __future__ import annotations

import numpy as np
import pytest

from tagcast.renderer import sampling_reference as R
from tagcast.model.camera import OrbitCamera
from tagcast.model.labels import labels_from_array
from tagcast.model.lut import LookupTable
from tagcast.model.volume import Volume

from tagcast.model.render_settings import RenderSettings
from tagcast.renderer import renderer as render

SIZE = (96, 80)
TIE_MARGIN = 1e-3
COLOURS = [(0.9, 0.1, 0.1), (0.1, 0.8, 0.2), (0.15, 0.3, 0.95), (0.95, 0.85, 0.1),
           (0.8, 0.2, 0.9), (0.1, 0.9, 0.9), (1.0, 0.55, 0.0)]
VIEWS = {"superior": (180.0, 90.0, 2), "left": (90.0, 0.0, 0)}   # (azimuth, elevation, view axis)


def _extruded(map2d, axis, depth):
    """(X, Y, Z) labels: ``map2d`` over the two axes other than ``axis``, repeated along it."""
    arr = np.repeat(np.expand_dims(map2d, axis), depth, axis=axis)
    return np.ascontiguousarray(arr)


def _scene(labels_xyz, spacing):
    affine = np.diag([*spacing, 1.0])
    vol = Volume(data=labels_xyz.astype(np.float32) * 0.1, spacing=tuple(spacing), affine=affine)
    lab = labels_from_array(labels_xyz, affine=affine, spacing=spacing)
    lut = LookupTable.for_values(lab.values)
    for v in lab.values[1:]:
        lut.update(int(v), rgba=(*COLOURS[(int(v) - 1) % len(COLOURS)], 1.0), mode="dvr", visible=True)
    return vol, lab, lut


def _pixel_voxel_coords(camera, affine, size):
    """Continuous voxel coordinates of every pixel centre (row 0 = top), on the z_ndc = 0 plane."""
    w, h = size
    cols, rows = np.meshgrid(np.arange(w), np.arange(h))
    ndc = np.stack([(cols + 0.5) / w * 2 - 1, 1 - (rows + 0.5) / h * 2,
                    np.zeros_like(cols, float), np.ones_like(cols, float)], -1).reshape(-1, 4)
    inv = np.linalg.inv(camera.projection_matrix(w / h) @ camera.view_matrix())
    world = ndc @ inv.T
    world = world[:, :3] / world[:, 3:]
    vox = np.c_[world, np.ones(len(world))] @ np.linalg.inv(affine).T
    return vox[:, :3]


def _render(gl_ctx, vol, lab, lut, camera, mode, skip=False):
    settings = RenderSettings(mode=mode, shading=False, skip=skip, background=(0, 0, 0, 1), step=0.5)
    img = render.render_image(vol, lab, lut, camera, settings, size=SIZE, ctx=gl_ctx)
    assert img.shape == (SIZE[1], SIZE[0], 4)
    return img


def _inside(vox, shape, view_axis):
    # pixels whose ray runs inside the volume's box (which reaches half a voxel beyond the
    # outer voxel centres, where clamp-to-edge decides), minus a 0.05-voxel rim
    others = [a for a in range(3) if a != view_axis]
    n = np.array(shape)
    return np.all((vox[:, others] > -0.45) & (vox[:, others] < n[others] - 0.55), axis=1)


def _map(kind, rng):
    if kind == "dense":
        return rng.integers(0, 6, (17, 15)).astype(np.uint8)      # many 3- and 4-ID cells
    # sparse: random patches in an empty field, so brick skipping has empty bricks to jump
    out = np.zeros((70, 60), np.uint8)
    for x0, y0 in ((3, 4), (40, 8), (20, 38), (52, 45)):
        out[x0:x0 + 12, y0:y0 + 11] = rng.integers(0, 6, (12, 11))
    return out


@pytest.mark.parametrize("view", sorted(VIEWS))
@pytest.mark.parametrize("mode", ["nearest", "snap", "membership"])
@pytest.mark.parametrize("kind, skip", [("dense", False), ("sparse", True)])
def test_first_hit_id_equals_reference(gl_ctx, mode, view, kind, skip):
    azimuth, elevation, axis = VIEWS[view]
    rng = np.random.default_rng(7)
    map2d = _map(kind, rng)
    labels = _extruded(map2d, axis, 5 if kind == "dense" else 40)
    spacing = (1.0, 1.25, 0.8)
    vol, lab, lut = _scene(labels, spacing)
    camera = OrbitCamera.framing(vol.affine, labels.shape, azimuth=azimuth, elevation=elevation,
                                 orthographic=True, zoom=1.7)
    img = _render(gl_ctx, vol, lab, lut, camera, mode, skip)

    vox = _pixel_voxel_coords(camera, vol.affine, SIZE)
    keep = _inside(vox, labels.shape, axis)
    margin = R.decision_margin(lab.ids, vox, mode)
    keep &= margin > TIE_MARGIN
    assert keep.sum() > 0.5 * len(keep), f"only {keep.sum()} of {len(keep)} pixels comparable"

    table = lut.rgba_array(lab.values).astype(np.float64)
    got = R.match_lut_colour(img.reshape(-1, 4)[:, :4] / 255.0, table, atol=1.5 / 255)
    black = np.all(img.reshape(-1, 4)[:, :3] == 0, axis=1)
    got = np.where(black, 0, got)                               # background = anonymous
    want = R.sample_ids(lab.ids, vox, mode)
    bad = keep & (got != want)
    n_complex = int((keep & (R.distinct_corner_count(lab.ids, vox) >= 3)).sum())
    assert n_complex > 50, "the test map must exercise cells with three or more IDs"
    # the picture must tell the rules apart, or agreeing with one of them proves nothing
    for other in R.RULES:
        if other != mode:
            assert np.count_nonzero(keep & (got != R.sample_ids(lab.ids, vox, other))) > 20
    assert not bad.any(), (f"{mode}/{view}: {int(bad.sum())} of {int(keep.sum())} pixels differ "
                           f"from the CPU reference (e.g. voxel {vox[bad][0]}, shader "
                           f"{got[bad][0]}, reference {want[bad][0]})")


def test_focus_hides_before_interpolation_like_reference(gl_ctx):
    azimuth, elevation, axis = VIEWS["superior"]
    rng = np.random.default_rng(11)
    map2d = rng.integers(0, 5, (15, 13)).astype(np.uint8)
    labels = _extruded(map2d, axis, 4)
    vol, lab, lut = _scene(labels, (1.0, 1.0, 1.0))
    lut.update(2, visible=False)
    camera = OrbitCamera.framing(vol.affine, labels.shape, azimuth=azimuth, elevation=elevation,
                                 orthographic=True, zoom=1.7)
    img = _render(gl_ctx, vol, lab, lut, camera, "membership")
    vox = _pixel_voxel_coords(camera, vol.affine, SIZE)
    focus = lut.focus_array(lab.values)
    keep = _inside(vox, labels.shape, axis) & (R.decision_margin(lab.ids, vox, "membership", focus) > TIE_MARGIN)
    table = lut.rgba_array(lab.values).astype(np.float64)
    got = R.match_lut_colour(img.reshape(-1, 4) / 255.0, table, focus, atol=1.5 / 255)
    got = np.where(np.all(img.reshape(-1, 4)[:, :3] == 0, axis=1), 0, got)
    want = R.sample_membership(lab.ids, vox, focus)
    assert not np.any(want[keep] == 2)
    assert np.array_equal(got[keep], want[keep])


def test_rgba_mode_colours_equal_reference(gl_ctx):
    # no anonymous voxels: every interpolated sample is opaque, so the first sample is the pixel
    azimuth, elevation, axis = VIEWS["superior"]
    rng = np.random.default_rng(5)
    map2d = rng.integers(1, 5, (15, 13)).astype(np.uint8)
    labels = _extruded(map2d, axis, 4)
    vol, lab, lut = _scene(labels, (1.0, 1.0, 1.0))
    camera = OrbitCamera.framing(vol.affine, labels.shape, azimuth=azimuth, elevation=elevation,
                                 orthographic=True, zoom=1.7)
    img = _render(gl_ctx, vol, lab, lut, camera, "rgba")
    vox = _pixel_voxel_coords(camera, vol.affine, SIZE)
    keep = _inside(vox, labels.shape, axis)
    table = lut.rgba_array(lab.values).astype(np.float64)
    want = R.sample_rgba(lab.ids, vox, table)
    got = img.reshape(-1, 4)[:, :3] / 255.0
    err = np.abs(got[keep] - want[keep, :3]).max(axis=1)
    assert err.max() <= 1.0 / 255, f"max colour error {err.max() * 255:.2f}/255 (8-bit rounding is 0.5)"
    # and the picture really holds colours of no object (the paper's Figs. 1-2)
    shown = np.c_[got, np.ones(len(got))][keep]
    simple = R.distinct_corner_count(lab.ids, vox)[keep] == 1
    assert simple.sum() > 50 and R.is_lut_colour(shown[simple], table).all()
    assert (~R.is_lut_colour(shown, table)).mean() > 0.3
