"""Partial uploads, resource release and picking of the VolumeRenderer."""

import numpy as np
import pytest

from tagcast.errors import TagcastError
from tagcast.model.labels import labels_from_array
from tagcast.renderer.renderer import VolumeRenderer
from tagcast.model.render_settings import RenderSettings

from tests.renderer.test_render_modes import camera_for, flat_lut, spheres


@pytest.fixture
def setup(gl_ctx):
    vol, labels = spheres(32)
    lut = flat_lut(labels)
    cam = camera_for(vol, azimuth=20, elevation=10)
    r = VolumeRenderer(gl_ctx, brick_size=4)  # small bricks so hiding one object changes some
    r.set_volume(vol, labels)
    fbo = gl_ctx.simple_framebuffer((64, 64))
    yield r, fbo, vol, labels, lut, cam
    fbo.release()
    r.release()


def frame(r, fbo, cam, lut, **kw):
    fbo.use()
    fbo.clear()
    r.render(fbo, (0, 0, 64, 64), cam, lut, RenderSettings(**kw))
    return np.frombuffer(fbo.read(components=3), np.uint8).reshape(64, 64, 3)


def snapshot(r):
    return {k: dict(v) for k, v in r.upload_counts.items()}


def changed(before, after):
    return {k for k in after if after[k] != before[k]}


def test_lut_edits_upload_only_what_they_touch(setup):
    r, fbo, vol, labels, lut, cam = setup
    frame(r, fbo, cam, lut)
    s0 = snapshot(r)
    img0 = frame(r, fbo, cam, lut)
    assert changed(s0, snapshot(r)) == set()  # nothing changed → nothing uploaded
    v1, v2 = (int(v) for v in labels.values[1:3])
    lut.update(v1, rgba=(0.2, 0.4, 0.6, 1.0))
    s1 = snapshot(r)
    img1 = frame(r, fbo, cam, lut)
    assert changed(s1, snapshot(r)) == {"lut"}
    assert not np.array_equal(img0, img1)
    lut.update(v2, visible=False)  # focus change: LUT + bricks
    s2 = snapshot(r)
    frame(r, fbo, cam, lut)
    assert changed(s2, snapshot(r)) == {"lut", "bricks"}
    lut.update(v1, mode="iso")     # mode change: the per-object table only
    s3 = snapshot(r)
    frame(r, fbo, cam, lut)
    assert changed(s3, snapshot(r)) == {"objects"}


def test_label_region_upload_writes_only_that_region(setup):
    r, fbo, vol, labels, lut, cam = setup
    before = frame(r, fbo, cam, lut)
    s0 = snapshot(r)
    ids = labels.ids.copy()
    ids[10:20, 10:20, 0:32] = 2
    edited = type(labels)(ids=ids, values=labels.values, affine=labels.affine, spacing=labels.spacing)
    r.set_labels(edited, region=(slice(10, 20), slice(10, 20), slice(0, 32)))
    after = snapshot(r)
    assert after["ids"]["bytes"] - s0["ids"]["bytes"] == 10 * 10 * 32
    assert changed(s0, after) == {"ids"}
    img = frame(r, fbo, cam, lut)
    assert not np.array_equal(before, img)
    # the same picture as a full upload of the edited labels
    r2 = VolumeRenderer(r.ctx, brick_size=4)
    r2.set_volume(vol, edited)
    try:
        assert np.array_equal(img, frame(r2, fbo, cam, lut))
    finally:
        r2.release()


def test_replaced_textures_are_released(setup, gl_ctx):
    r, fbo, vol, labels, lut, cam = setup
    live = r.textures.live_textures()
    old = r.textures.tex["ids"]
    for _ in range(1000):
        r.set_labels(labels)
    assert r.textures.live_textures() == live
    assert r.textures.released_count >= 1000
    assert type(old.mglo).__name__ == "InvalidObject"  # moderngl's marker for a released object
    frame(r, fbo, cam, lut)  # still renders


def test_pick_returns_file_label_values(setup):
    r, fbo, vol, labels, lut, cam = setup
    img = frame(r, fbo, cam, lut, shading=False)
    table = {tuple((np.array(e.rgba[:3]) * 255).round().astype(int)): v for v, e in lut.entries.items()}
    hits = 0
    for y in range(0, 64, 4):
        for x in range(0, 64, 4):
            colour = tuple(int(c) for c in img[63 - y, x])  # image rows are bottom-up; pick is top-left
            got = r.pick(x, y)
            if colour == (0, 0, 0):
                assert got is None
            else:
                assert got == table[colour]
                hits += 1
    assert hits > 20
    assert r.pick(-1, 5) is None and r.pick(64, 0) is None


def test_bad_use_gives_clean_errors(gl_ctx):
    vol, labels = spheres(16)
    r = VolumeRenderer(gl_ctx)
    try:
        with pytest.raises(TagcastError, match="set_volume"):
            r.set_labels(labels)
        r.set_volume(vol)
        with pytest.raises(TagcastError, match="needs labels"):
            r.render(gl_ctx.screen, (0, 0, 8, 8), camera_for(vol), flat_lut(labels), RenderSettings())
        wrong = labels_from_array(np.zeros((8, 8, 8), np.uint8), affine=np.eye(4), spacing=(1, 1, 1))
        with pytest.raises(TagcastError, match="same voxel grid"):
            r.set_labels(wrong)
    finally:
        r.release()


def test_a_volume_over_the_gl_3d_texture_limit_is_a_clear_error(gl_ctx):
    """The check sits in set_volume, so the window, the CLI and the API all get the same message."""
    import numpy as np
    import pytest

    from tagcast.errors import TagcastError
    from tagcast.renderer.renderer import VolumeRenderer
    from tagcast.model.volume import Volume

    limit = int(gl_ctx.info["GL_MAX_3D_TEXTURE_SIZE"])
    # a lazily-broadcast array: no memory is spent on the oversized axis
    data = np.broadcast_to(np.float32(0), (limit + 1, 2, 2))
    vol = Volume(data=data, spacing=(1.0, 1.0, 1.0), affine=np.eye(4), path="huge.nii.gz")
    r = VolumeRenderer(gl_ctx)
    try:
        with pytest.raises(TagcastError, match=r"huge\.nii\.gz.*" + str(limit)):
            r.set_volume(vol)
    finally:
        r.release()
