"""The raymarch shader's sampling modes, seen as pixels (headless EGL, real shaders).

Small scenes (32³–48³ voxels, 96–128 px images) keep llvmpipe fast.  The scene builders here are
imported by the other renderer test files.
"""

from __future__ import annotations

import numpy as np
import pytest

from tagcast.model.camera import OrbitCamera
from tagcast.model.labels import labels_from_array
from tagcast.model.lut import LookupTable, LutEntry
from tagcast.renderer.renderer import VolumeRenderer, render_image
from tagcast.model.render_settings import RenderSettings
from tagcast.renderer.sampling_reference import match_lut_colour
from tagcast.model.volume import Volume

TAGGED = ("nearest", "snap", "membership")


def spheres(n=40, spacing=(1.0, 1.0, 1.0), values=(7, 12, 30)):
    """Three touching spheres (file values ``values``) in an n³ grid, intensity = label-ish + noise."""
    x, y, z = np.mgrid[:n, :n, :n].astype(float)
    c = (n - 1) / 2
    lab = np.zeros((n, n, n), np.int32)
    lab[(x - c + 6) ** 2 + (y - c) ** 2 + (z - c) ** 2 < (n * 0.28) ** 2] = values[0]
    lab[(x - c - 7) ** 2 + (y - c) ** 2 + (z - c - 2) ** 2 < (n * 0.22) ** 2] = values[1]
    lab[(x - c) ** 2 + (y - c + 3) ** 2 + (z - c + 9) ** 2 < (n * 0.15) ** 2] = values[2]
    rng = np.random.default_rng(0)
    data = (lab.astype(np.float32) * 3 + rng.normal(0, 2, lab.shape)).astype(np.float32)
    aff = np.diag(list(spacing) + [1.0])
    vol = Volume(data, tuple(spacing), aff)
    labels = labels_from_array(lab, affine=aff, spacing=spacing)
    return vol, labels


def flat_lut(labels, alpha=1.0):
    """Fully saturated, well separated colours with the given alpha."""
    cols = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, 0, 1), (0, 1, 1)]
    lut = LookupTable()
    for i, v in enumerate(labels.values[1:]):
        lut.set_entry(LutEntry(int(v), f"o{v}", cols[i % len(cols)] + (alpha,)))
    return lut


def camera_for(vol, **kw):
    cam = OrbitCamera.framing(vol.affine, vol.data.shape, **kw)
    cam.zoom = 1.6
    return cam


FLAT = dict(shading=False, background=(0, 0, 0, 1))


@pytest.fixture(scope="module")
def scene():
    vol, labels = spheres()
    return vol, labels, flat_lut(labels), camera_for(vol, azimuth=30, elevation=20)


def rgba_table(lut, labels):
    return lut.rgba_array(labels.values).astype(float)


@pytest.mark.parametrize("mode", TAGGED)
def test_tagged_modes_show_only_lut_colours_and_background(gl_ctx, scene, mode):
    vol, labels, lut, cam = scene
    img = render_image(vol, labels, lut, cam, RenderSettings(mode=mode, **FLAT), (96, 96), ctx=gl_ctx)
    px = img.reshape(-1, 4) / 255.0
    table = rgba_table(lut, labels)
    table[0] = (0, 0, 0, 1)  # the background stands in for anonymous
    match = match_lut_colour(px, table)
    assert (match >= 0).all(), f"{(match < 0).sum()} pixels hold a colour of no object"
    assert len(set(match.tolist()) - {0}) == 3  # all three objects visible


def test_rgba_mode_shows_colours_of_no_object(gl_ctx, scene):
    vol, labels, lut, cam = scene
    img = render_image(vol, labels, lut, cam, RenderSettings(mode="rgba", **FLAT), (96, 96), ctx=gl_ctx)
    table = rgba_table(lut, labels)
    table[0] = (0, 0, 0, 1)
    bad = match_lut_colour(img.reshape(-1, 4) / 255.0, table) < 0
    assert bad.sum() > 50  # blended bands at every boundary


@pytest.mark.parametrize("mode", TAGGED + ("rgba",))
def test_hidden_object_never_appears_and_equals_removing_it(gl_ctx, scene, mode):
    vol, labels, lut, cam = scene
    hidden_value = int(labels.values[1])
    lut2 = lut.copy()
    lut2.update(hidden_value, visible=False)
    img = render_image(vol, labels, lut2, cam, RenderSettings(mode=mode, **FLAT), (96, 96), ctx=gl_ctx)
    red = np.all(img[..., :3] == (255, 0, 0), axis=-1)
    assert not red.any()
    # the same as a label volume where the object never existed (value → 0)
    removed = labels.original().copy()
    removed[removed == hidden_value] = 0
    labels_rm = labels_from_array(removed, affine=labels.affine, spacing=labels.spacing)
    lut_rm = flat_lut(labels)
    lut_rm.entries.pop(hidden_value)
    img_rm = render_image(vol, labels_rm, lut_rm, cam, RenderSettings(mode=mode, **FLAT), (96, 96),
                          ctx=gl_ctx)
    # the remaining colours must not depend on compact renumbering: compare as pictures
    assert np.array_equal(img, img_rm)


@pytest.mark.parametrize("mode", TAGGED + ("rgba",))
@pytest.mark.parametrize("shading", [False, True])
@pytest.mark.parametrize("object_modes", [False, True])
def test_skipping_is_exact(gl_ctx, scene, mode, shading, object_modes):
    vol, labels, lut, cam = scene
    lut2 = lut.copy()
    lut2.update(int(labels.values[2]), visible=False)
    lut2.update(int(labels.values[1]), rgba=(1, 0, 0, 0.3))
    if object_modes:
        lut2.update(int(labels.values[1]), mode="contour")
        lut2.update(int(labels.values[3]), mode="mip", ramp=(5.0, 40.0))
    r = VolumeRenderer(gl_ctx)
    r.measure_samples = True
    try:
        r.set_volume(vol, labels)
        out = {}
        for skip in (False, True):
            fbo = gl_ctx.simple_framebuffer((96, 96))
            fbo.use()
            fbo.clear()
            stats = r.render(fbo, (0, 0, 96, 96), cam, lut2, RenderSettings(mode=mode, skip=skip,
                                                                               shading=shading))
            out[skip] = (np.frombuffer(fbo.read(components=4), np.uint8), stats)
            fbo.release()
        assert np.array_equal(out[False][0], out[True][0])
        assert out[True][1].skipped_fraction > 0.3
        assert out[True][1].samples < 0.7 * out[False][1].samples
        assert out[True][1].samples_in_objects == out[False][1].samples_in_objects
    finally:
        r.release()


def test_halving_the_step_keeps_the_picture(gl_ctx, scene):
    vol, labels, _, cam = scene
    lut = flat_lut(labels, alpha=0.08)  # translucent: many samples contribute
    imgs = {s: render_image(vol, labels, lut, cam, RenderSettings(mode="membership", step=s, shading=False),
                            (96, 96), ctx=gl_ctx).astype(float) for s in (1.0, 0.5)}
    diff = np.abs(imgs[1.0] - imgs[0.5])[..., :3]
    assert imgs[0.5][..., :3].max() > 60  # the objects are there
    assert diff.mean() < 1.5 and np.percentile(diff, 99) < 25


def test_snap_equals_membership_when_cells_hold_two_ids(gl_ctx):
    # two objects filling the whole grid, split by a curved surface: every cell holds <= 2 IDs
    n = 32
    x, y, z = np.mgrid[:n, :n, :n]
    lab = np.where(x + 0.6 * y + 0.3 * z + 0.02 * (y - 16) ** 2 > 1.0 * n, 4, 9).astype(np.int32)
    aff = np.eye(4)
    vol = Volume(lab.astype(np.float32), (1, 1, 1), aff)
    labels = labels_from_array(lab, affine=aff, spacing=(1, 1, 1))
    lut = flat_lut(labels)
    lut.update(9, rgba=(0, 1, 0, 0.15))  # translucent: the interface inside is what we see
    cam = camera_for(vol, azimuth=40, elevation=25)
    imgs = [render_image(vol, labels, lut, cam, RenderSettings(mode=m), (96, 96), ctx=gl_ctx)
            for m in ("snap", "membership")]
    red = np.all(imgs[0][..., :3] > (60, 0, 0), axis=-1) & (imgs[0][..., 1] < imgs[0][..., 0])
    assert red.sum() > 200  # object 4 is seen through object 9
    assert np.array_equal(imgs[0], imgs[1])


def test_snap_and_membership_differ_where_three_objects_meet(gl_ctx, scene):
    vol, labels, lut, cam = scene
    a = render_image(vol, labels, lut, cam, RenderSettings(mode="snap", **FLAT), (128, 128), ctx=gl_ctx)
    b = render_image(vol, labels, lut, cam, RenderSettings(mode="membership", **FLAT), (128, 128), ctx=gl_ctx)
    assert not np.array_equal(a, b)


def test_three_hundred_ids_use_r16ui_end_to_end(gl_ctx):
    n = 40
    lab = np.zeros((n, n, n), np.int32)
    # 300 slabs of 2×2 columns through z, file values 1000..1299 (compact 1..300)
    k = 0
    for i in range(0, 40, 2):
        for j in range(0, 30, 2):
            lab[i:i + 2, j:j + 2, 5:35] = 1000 + k
            k += 1
    assert k == 300
    aff = np.eye(4)
    vol = Volume(lab.astype(np.float32), (1, 1, 1), aff)
    labels = labels_from_array(lab, affine=aff, spacing=(1, 1, 1))
    assert labels.ids.dtype == np.uint16 and labels.n_ids == 301
    lut = LookupTable()
    for v in labels.values[1:]:
        g = (int(v) - 1000) / 299.0
        lut.set_entry(LutEntry(int(v), "", (1.0, g, 0.0, 1.0)))
    cam = OrbitCamera.framing(aff, lab.shape, elevation=90, azimuth=180, orthographic=True)
    r = VolumeRenderer(gl_ctx)
    try:
        r.set_volume(vol, labels)
        fbo = gl_ctx.simple_framebuffer((160, 160))
        fbo.use()
        r.render(fbo, (0, 0, 160, 160), cam, lut, RenderSettings(mode="nearest", shading=False))
        img = np.frombuffer(fbo.read(components=3), np.uint8).reshape(160, 160, 3)
        greens = set(img[img[..., 0] == 255][:, 1].tolist())
        assert len(greens) > 250  # nearly every one of the 300 objects shows its own colour
        picked = {r.pick(x, y) for x in range(0, 160, 3) for y in range(0, 160, 3)}
        assert 1299 in picked and 1000 in picked and max(p for p in picked if p) == 1299
        fbo.release()
    finally:
        r.release()


def test_more_than_4096_ids_use_the_wrapped_table(gl_ctx):
    # 5000 objects: one 2×2 column each through z; the LUT wraps to 4096 columns × 2 rows
    lab = np.zeros((100, 100, 6), np.int32)
    for k in range(5000):
        i, j = divmod(k, 50)
        lab[i, 2 * j:2 * j + 2, 1:5] = 10 + k  # columns of 1×2 voxels, 100 × 50 of them
    aff = np.eye(4)
    vol = Volume(lab.astype(np.float32), (1, 1, 1), aff)
    labels = labels_from_array(lab, affine=aff, spacing=(1, 1, 1))
    assert labels.n_ids == 5001
    lut = LookupTable()
    for v in labels.values[1:]:
        k = int(v) - 10
        lut.set_entry(LutEntry(int(v), "", ((k % 251) / 250.0, (k // 251) / 20.0, 1.0, 1.0)))
    cam = OrbitCamera.framing(aff, lab.shape, elevation=90, azimuth=180, orthographic=True)
    r = VolumeRenderer(gl_ctx)
    try:
        r.set_volume(vol, labels)
        fbo = gl_ctx.simple_framebuffer((200, 200))
        fbo.use()
        r.render(fbo, (0, 0, 200, 200), cam, lut, RenderSettings(mode="nearest", shading=False))
        img = np.frombuffer(fbo.read(components=3), np.uint8).reshape(200, 200, 3)[::-1]
        hits = 0
        for y in range(1, 200, 4):
            for x in range(1, 200, 4):
                v = r.pick(x, y)
                if v is None:
                    continue
                k = v - 10
                want = np.round(np.array([(k % 251) / 250.0, (k // 251) / 20.0, 1.0]) * 255)
                assert np.abs(img[y, x].astype(int) - want).max() <= 1, (x, y, v)
                hits += 1
        assert hits > 1000
        assert max(r.pick(x, y) or 0 for x in range(0, 200, 2) for y in range(0, 200, 2)) > 4106
        fbo.release()
    finally:
        r.release()


@pytest.mark.parametrize("mode,context", [("baseline", False), ("snap", True), ("nearest", True),
                                          ("membership", True), ("rgba", True)])
@pytest.mark.parametrize("shading", [False, True])
def test_transfer_function_skipping_is_exact(gl_ctx, scene, mode, context, shading):
    """Baseline skips bricks where the TF is transparent; tagged modes with context skip bricks
    where no visible object is and the context TF is transparent too."""
    vol, labels, lut, cam = scene
    lut2 = lut.copy()
    lut2.update(int(labels.values[2]), visible=False)
    r = VolumeRenderer(gl_ctx, brick_size=8)
    r.measure_samples = True
    fbo = gl_ctx.simple_framebuffer((96, 96))
    try:
        r.set_volume(vol, labels)
        out = {}
        for skip in (False, True):
            fbo.use()
            fbo.clear()
            st = r.render(fbo, (0, 0, 96, 96), cam, lut2, RenderSettings(
                mode=mode, skip=skip, shading=shading, context=context, context_opacity=0.3))
            out[skip] = (np.frombuffer(fbo.read(components=4), np.uint8), st)
        assert out[False][0].reshape(96, 96, 4)[..., :3].max() > 30
        assert np.array_equal(out[False][0], out[True][0])
        assert out[True][1].skipped_fraction > 0.2
    finally:
        fbo.release()
        r.release()
