"""Per-object modes, context, crop box, spacing, cost view, resolution scale, background."""

import numpy as np
import pytest

from tagcast.model.camera import OrbitCamera
from tagcast.model.labels import labels_from_array
from tagcast.model.lut import LookupTable, LutEntry
from tagcast.renderer.renderer import VolumeRenderer, render_image
from tagcast.model.render_settings import RenderSettings
from tagcast.model.volume import Volume

from tests.renderer.test_render_modes import camera_for, flat_lut, spheres


def ball(n=40, spacing=(1.0, 1.0, 1.0), radius_mm=14.0):
    """One ball of radius ``radius_mm`` (in mm) with intensity rising towards its centre."""
    sp = np.array(spacing)
    idx = np.stack(np.mgrid[:n, :n, :n], -1).astype(float)
    centre = (np.array([n, n, n]) - 1) / 2 * sp
    r = np.linalg.norm(idx * sp - centre, axis=-1)
    lab = (r < radius_mm).astype(np.int32) * 3
    data = np.clip(1.0 - r / radius_mm, 0, 1).astype(np.float32)
    aff = np.diag(list(sp) + [1.0])
    return Volume(data, tuple(spacing), aff), labels_from_array(lab, affine=aff, spacing=spacing)


def silhouette(img):
    fg = img[..., :3].max(-1) > 10
    rows, cols = np.nonzero(fg)
    return rows.max() - rows.min() + 1, cols.max() - cols.min() + 1, fg


def test_anisotropic_spacing_keeps_a_ball_round(gl_ctx):
    vol, labels = ball(n=40, spacing=(0.7, 0.7, 2.1), radius_mm=12.0)  # z voxels 3x longer
    lut = flat_lut(labels)
    cam = OrbitCamera.framing(vol.affine, vol.data.shape, orthographic=True)  # anterior
    img = render_image(vol, labels, lut, cam, RenderSettings(mode="membership", shading=False),
                       (128, 128), ctx=gl_ctx)
    h, w, _ = silhouette(img)
    assert abs(h - w) <= 2, (h, w)
    # and the ball has its true size in mm: diameter 24 mm of the 2·radius frame
    frame_mm = 2 * cam.radius
    assert abs(w * frame_mm / 128 - 24.0) < 2.0


def test_object_modes_iso_mip_contour_change_the_picture_as_described(gl_ctx):
    vol, labels = ball()
    cam = camera_for(vol)
    base = dict(mode="membership", shading=False)
    imgs = {}
    for mode in ("dvr", "iso", "mip", "contour"):
        lut = LookupTable()
        lut.set_entry(LutEntry(3, "ball", (1.0, 1.0, 1.0, 0.05), mode=mode))
        imgs[mode] = render_image(vol, labels, lut, cam, RenderSettings(**base), (96, 96), ctx=gl_ctx)
    c = 48
    centre = {m: float(imgs[m][c - 2:c + 2, c - 2:c + 2, 0].mean()) for m in imgs}
    # iso: the first hit is an opaque surface whatever the LUT alpha (0.05): full white,
    # brighter than dvr through the whole faint ball
    assert centre["iso"] > centre["dvr"]
    assert centre["iso"] > 250
    # mip: colour × max intensity along the ray inside the ball (≈ 1 at the centre) × alpha
    assert abs(centre["mip"] - 0.05 * 255) < 3
    edge_col = next(x for x in range(96) if imgs["mip"][c, x, 0] > 0)
    assert imgs["mip"][c, edge_col, 0] < centre["mip"]  # rim rays miss the bright centre
    # contour: the rim is brighter than the face-on centre
    row = imgs["contour"][c, :, 0].astype(int)
    assert row.max() > 3 * max(row[c - 2:c + 2].max(), 1)


def test_ramp_modulates_an_object_by_intensity(gl_ctx):
    vol, labels = ball()
    cam = camera_for(vol)
    lut = LookupTable()
    lut.set_entry(LutEntry(3, "ball", (1.0, 1.0, 1.0, 0.2), ramp=(0.5, 0.9)))
    img = render_image(vol, labels, lut, cam, RenderSettings(mode="nearest", shading=False), (96, 96),
                       ctx=gl_ctx)
    flat = LookupTable()
    flat.set_entry(LutEntry(3, "ball", (1.0, 1.0, 1.0, 0.2)))
    img_flat = render_image(vol, labels, flat, cam, RenderSettings(mode="nearest", shading=False), (96, 96),
                            ctx=gl_ctx)
    _, _, fg_ramp = silhouette(img)
    _, _, fg_flat = silhouette(img_flat)
    assert fg_ramp.sum() < 0.6 * fg_flat.sum()  # only the bright core (intensity > 0.5) shows


def test_context_draws_anonymous_voxels_faintly(gl_ctx):
    vol, labels = spheres(32)
    vol.data[:] = 1.0  # anonymous space is bright: shows through the TF only with context on
    lut = flat_lut(labels)
    cam = camera_for(vol)
    tf = [(0.0, 1, 1, 1, 0.0), (1.0, 1, 1, 1, 1.0)]
    off = render_image(vol, labels, lut, cam, RenderSettings(mode="snap", transfer_function=tf), (64, 64),
                       ctx=gl_ctx)
    on = render_image(vol, labels, lut, cam, RenderSettings(mode="snap", transfer_function=tf, context=True,
                                                            context_opacity=0.05), (64, 64), ctx=gl_ctx)
    bg_off = (off[..., :3].max(-1) == 0)
    assert bg_off.sum() > 500
    assert on[bg_off][:, :3].mean() > 20         # the box of anonymous voxels now shows
    assert on[bg_off][:, :3].max() < 255


def test_crop_box_removes_the_cut_part(gl_ctx):
    vol, labels = spheres(32)
    lut = flat_lut(labels)
    cam = OrbitCamera.framing(vol.affine, vol.data.shape, orthographic=True)  # anterior: +x → image left
    full = render_image(vol, labels, lut, cam, RenderSettings(mode="nearest"), (64, 64), ctx=gl_ctx)
    half = render_image(vol, labels, lut, cam, RenderSettings(mode="nearest", clip_max=(0.5, 1, 1)), (64, 64),
                        ctx=gl_ctx)
    fg_full = full[..., :3].max(-1) > 0
    fg_half = half[..., :3].max(-1) > 0
    assert fg_half.sum() < fg_full.sum()
    assert fg_full[:, :30].any()
    assert not fg_half[:, :30].any()  # the patient's right half (+x, image left) is cut away


def test_background_colour_fills_empty_pixels(gl_ctx):
    vol, labels = spheres(24)
    img = render_image(vol, labels, flat_lut(labels), camera_for(vol),
                       RenderSettings(mode="nearest", background=(0.2, 0.4, 0.6)), (48, 48), ctx=gl_ctx)
    assert tuple(img[0, 0]) == (51, 102, 153, 255)


def test_cost_view_shows_fewer_samples_with_skipping(gl_ctx):
    vol, labels = spheres(40)
    lut = flat_lut(labels, alpha=0.1)
    lut.update(int(labels.values[2]), visible=False)
    cam = camera_for(vol)
    r = VolumeRenderer(gl_ctx, brick_size=8)
    r.set_volume(vol, labels)
    fbo = gl_ctx.simple_framebuffer((64, 64))
    try:
        pics = {}
        for skip in (False, True):
            fbo.use()
            r.render(fbo, (0, 0, 64, 64), cam, lut, RenderSettings(mode="snap", skip=skip, cost_view=True))
            pics[skip] = np.frombuffer(fbo.read(components=3), np.uint8).reshape(64, 64, 3).astype(int)
        # heat map: blue (few samples) → red (many); skipping makes it bluer
        assert pics[True][..., 2].mean() > pics[False][..., 2].mean() or \
            pics[True][..., 0].mean() < pics[False][..., 0].mean()
        assert not np.array_equal(pics[True], pics[False])
    finally:
        fbo.release()
        r.release()


def test_resolution_scale_renders_fewer_pixels_into_the_full_viewport(gl_ctx):
    vol, labels = spheres(32)
    lut = flat_lut(labels)
    cam = camera_for(vol)
    r = VolumeRenderer(gl_ctx)
    r.set_volume(vol, labels)
    fbo = gl_ctx.simple_framebuffer((80, 60))
    try:
        fbo.use()
        st = r.render(fbo, (0, 0, 80, 60), cam, lut, RenderSettings(resolution_scale=0.5))
        assert st.size == (40, 30)
        low = np.frombuffer(fbo.read(components=3), np.uint8).reshape(60, 80, 3)
        st = r.render(fbo, (0, 0, 80, 60), cam, lut, RenderSettings())
        full = np.frombuffer(fbo.read(components=3), np.uint8).reshape(60, 80, 3)
        assert st.size == (80, 60)
        fg_low, fg_full = low.max(-1) > 0, full.max(-1) > 0
        assert (fg_low == fg_full).mean() > 0.9  # the same picture, coarser
        assert r.pick(40, 30) is not None
    finally:
        fbo.release()
        r.release()


@pytest.mark.parametrize("view", ["anterior", "posterior", "left", "right", "superior", "inferior"])
def test_standard_views_put_the_right_side_right(gl_ctx, view):
    # a marker object at the patient's right-anterior-superior corner
    n = 24
    lab = np.zeros((n, n, n), np.int32)
    lab[2:10, 2:22, 2:22] = 1          # small x: the patient's left
    lab[16:22, 2:22, 2:22] = 2         # large x: the patient's right (RAS+)
    aff = np.eye(4)
    vol = Volume(lab.astype(np.float32), (1, 1, 1), aff)
    labels = labels_from_array(lab, affine=aff, spacing=(1, 1, 1))
    lut = LookupTable()
    lut.set_entry(LutEntry(1, "left side", (0, 1, 0, 1)))
    lut.set_entry(LutEntry(2, "right side", (1, 0, 0, 1)))
    cam = OrbitCamera.framing(aff, lab.shape, orthographic=True)
    cam.set_view(view)
    img = render_image(vol, labels, lut, cam, RenderSettings(mode="nearest", shading=False), (48, 48),
                       ctx=gl_ctx)
    red = np.nonzero(img[..., 0] == 255)[1]
    green = np.nonzero(img[..., 1] == 255)[1]
    if view in ("left", "right"):
        # looking along the x axis: the nearer slab hides the other one
        nearer, hidden = (green, red) if view == "left" else (red, green)
        assert len(nearer) > 100 and len(hidden) == 0
        return
    # facing the patient (anterior) or looking up from the feet (inferior, anterior up): the
    # patient's right is on the image left; from behind or from above it is on the image right
    if view in ("anterior", "inferior"):
        assert red.mean() < green.mean()
    else:
        assert red.mean() > green.mean()


def test_an_oblique_affine_keeps_a_ball_round_and_centred(gl_ctx):
    vol, labels = ball(n=40, spacing=(1.0, 1.0, 1.0), radius_mm=12.0)
    t = np.radians(30)
    rot = np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]])
    aff = np.eye(4)
    aff[:3, :3] = rot @ np.diag([0.8, 1.2, 1.0])     # oblique and anisotropic
    aff[:3, 3] = (50.0, -20.0, 10.0)
    vol.affine = aff
    labels.affine = aff
    x, y, z = np.mgrid[:40, :40, :40]
    world = np.stack([x, y, z, np.ones_like(x)], -1) @ aff.T
    centre = aff @ np.array([19.5, 19.5, 19.5, 1.0])
    r = np.linalg.norm(world[..., :3] - centre[:3], axis=-1)
    ids = (r < 12.0).astype(np.uint8)
    labels = labels_from_array(ids * 3, affine=aff, spacing=(0.8, 1.2, 1.0))
    cam = OrbitCamera.framing(aff, (40, 40, 40), orthographic=True)
    img = render_image(vol, labels, flat_lut(labels), cam, RenderSettings(mode="snap", shading=False),
                       (128, 128), ctx=gl_ctx)
    h, w, fg = silhouette(img)
    assert abs(h - w) <= 2, (h, w)
    rows, cols = np.nonzero(fg)
    assert abs(rows.mean() - 63.5) < 2 and abs(cols.mean() - 63.5) < 2
