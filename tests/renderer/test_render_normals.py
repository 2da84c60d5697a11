"""Membership normals (CPU, numba) and how shading uses them."""

import numpy as np

from tagcast.renderer.normals import decode_normals, membership_normals
from tagcast.renderer.renderer import VolumeRenderer, render_image
from tagcast.model.render_settings import RenderSettings

from tests.renderer.test_render_modes import camera_for, flat_lut, spheres


def decode(enc):
    return decode_normals(enc)


def test_ball_normals_point_radially_and_interior_has_none():
    n = 32
    x, y, z = np.mgrid[:n, :n, :n]
    c = 15.5
    ids = (((x - c) ** 2 + (y - c) ** 2 + (z - c) ** 2) < 10 ** 2).astype(np.uint8)
    enc = membership_normals(ids)
    assert (enc[15, 15, 15] == 0).all()                   # deep inside: no gradient
    surface = (ids == 1) & (enc[..., 0] > 0)
    pts = np.argwhere(surface)
    g = decode(enc[surface])
    radial = (pts - c) / np.linalg.norm(pts - c, axis=1, keepdims=True)
    cos = (g * radial).sum(1) / np.linalg.norm(g, axis=1)
    assert np.median(cos) < -0.95                          # inwards, along the radius
    assert np.percentile(cos, 95) < -0.8


def test_region_result_equals_the_block_of_the_full_result():
    rng = np.random.default_rng(2)
    ids = (rng.random((20, 18, 16)) < 0.3).astype(np.uint8) * rng.integers(1, 4, (20, 18, 16)).astype(np.uint8)
    region = (slice(3, 11), slice(0, 7), slice(9, 16))
    assert np.array_equal(membership_normals(ids, region), membership_normals(ids)[region])


def test_label_region_edit_patches_normals_only_there(gl_ctx):
    vol, labels = spheres(32)
    lut = flat_lut(labels)
    cam = camera_for(vol)
    r = VolumeRenderer(gl_ctx)
    fbo = gl_ctx.simple_framebuffer((48, 48))
    try:
        r.set_volume(vol, labels)
        fbo.use()
        r.render(fbo, (0, 0, 48, 48), cam, lut, RenderSettings(shading=True))
        full = r.upload_counts["normals"]["bytes"]
        assert full == 32 ** 3 * 2                       # 2 bytes a voxel (octahedral)
        ids = labels.ids.copy()
        ids[4:8, 4:8, 4:8] = 1
        edited = type(labels)(ids=ids, values=labels.values, affine=labels.affine, spacing=labels.spacing)
        r.set_labels(edited, region=(slice(4, 8), slice(4, 8), slice(4, 8)))
        r.render(fbo, (0, 0, 48, 48), cam, lut, RenderSettings(shading=True))
        assert r.upload_counts["normals"]["bytes"] - full == 8 ** 3 * 2  # block + 2-voxel margin
    finally:
        fbo.release()
        r.release()


def test_shading_changes_brightness_across_a_ball_but_not_its_outline(gl_ctx):
    vol, labels = spheres(40)
    lut = flat_lut(labels)
    cam = camera_for(vol)
    flat = render_image(vol, labels, lut, cam, RenderSettings(mode="snap", shading=False), (96, 96), ctx=gl_ctx)
    lit = render_image(vol, labels, lut, cam, RenderSettings(mode="snap", shading=True), (96, 96), ctx=gl_ctx)
    fg_flat = flat[..., :3].max(-1) > 0
    fg_lit = lit[..., :3].max(-1) > 0
    assert (fg_flat == fg_lit).mean() > 0.995
    red = lit[fg_lit & (flat[..., 0] == 255)][:, 0].astype(int)
    assert red.max() - red.min() > 80                       # lit and unlit sides
    for nf in ("intensity",):
        alt = render_image(vol, labels, lut, cam, RenderSettings(mode="snap", normals_from=nf), (96, 96),
                           ctx=gl_ctx)
        assert not np.array_equal(alt, lit)


def test_snap_and_membership_shade_smoothly_across_voxels(gl_ctx):
    """A shaded voxelised sphere: snap/membership blend the corner normals of the hit object, so
    the lit surface has far fewer creases (luminance second-difference spikes) than `nearest`,
    which lights every voxel as a flat facet.  With one normal per voxel both looked the same
    (crease fraction 0.078 vs 0.082 measured)."""
    import numpy as np

    from tagcast.model.camera import OrbitCamera
    from tagcast.model.labels import labels_from_array
    from tagcast.model.lut import LookupTable
    from tagcast.renderer.renderer import render_image
    from tagcast.model.render_settings import RenderSettings
    from tagcast.model.volume import Volume

    n = 20
    g = np.indices((n, n, n)).transpose(1, 2, 3, 0) - 9.5
    lab = ((g ** 2).sum(-1) < 7.3 ** 2).astype(np.uint8)
    vol = Volume(data=lab.astype(np.float32) * 100, spacing=(1, 1, 1), affine=np.eye(4))
    labels = labels_from_array(lab, affine=np.eye(4), spacing=(1, 1, 1))
    lut = LookupTable.for_values(labels.values)
    lut.update(1, rgba=(1.0, 0.5, 0.2, 1.0))
    cam = OrbitCamera.framing(np.eye(4), lab.shape)
    cam.zoom = 1.6

    def crease_fraction(mode):
        img = render_image(vol, labels, lut, cam, RenderSettings(mode=mode, step=0.25), (256, 256),
                           ctx=gl_ctx).astype(float)
        lum, inside = img[..., :3].mean(-1), img[..., 3] > 250
        core = (inside[1:-1, 1:-1] & inside[2:, 1:-1] & inside[:-2, 1:-1]
                & inside[1:-1, 2:] & inside[1:-1, :-2])
        c = lum[1:-1, 1:-1]
        d2 = np.abs(lum[2:, 1:-1] + lum[:-2, 1:-1] - 2 * c) + np.abs(lum[1:-1, 2:] + lum[1:-1, :-2] - 2 * c)
        assert core.sum() > 10000, "the sphere should fill much of the picture"
        return float((d2[core] > 6).mean())

    facets = crease_fraction("nearest")
    for mode in ("snap", "membership"):
        assert crease_fraction(mode) < 0.7 * facets
