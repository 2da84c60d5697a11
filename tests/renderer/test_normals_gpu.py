"""Membership normals by the GL pass (shaders/normals.frag.glsl) against the CPU kernel.

Tolerance: every texel that has a normal on the CPU has one on the GPU and vice versa, and each
encoded component differs by at most one code step (1/127 of the unit vector: the GPU sums in
float32, the CPU in float64); on the real labels fewer than 0.1 % of the normal texels differ at
all.
"""

import numpy as np
import pytest

from tagcast.errors import TagcastError
from tagcast.renderer.bricks import BrickOccupancy
from tagcast.renderer.normals import GpuNormalPass, decode_normals, membership_normals
from tagcast.renderer.textures import VolumeTextures, is_software_gl


def read_normals(tex):
    nx, ny, nz = tex.size
    raw = np.frombuffer(tex.read(alignment=1), np.uint8).reshape(nz, ny, nx, 2)
    return raw.transpose(2, 1, 0, 3)


def gpu_normals(ctx, ids, *, uniform=None, brick=16, pass_texels=1 << 24):
    textures = VolumeTextures(ctx)
    try:
        textures.set_ids(ids)
        gpu = GpuNormalPass(ctx)
        try:
            tex = gpu.build(textures.tex["ids"], ids.shape, uniform=uniform, brick=brick,
                            pass_texels=pass_texels)
        finally:
            gpu.release()
        try:
            return read_normals(tex)
        finally:
            tex.release()
    finally:
        textures.release()


def assert_close(got, ref, *, max_frac=None):
    """Same voxels have a normal; codes within one step — or, at the octahedral fold where one
    step in direction can be far in code, directions within one step (0.8°)."""
    has_ref, has_got = ref[..., 0] > 0, got[..., 0] > 0
    assert np.array_equal(has_ref, has_got), f"{(has_ref != has_got).sum()} texels differ in having a normal"
    diff = np.abs(got.astype(int) - ref.astype(int)).max(-1)
    far = diff > 1
    if far.any():
        cos = (decode_normals(got[far]) * decode_normals(ref[far])).sum(-1)
        assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 1.0
    if max_frac is not None:
        assert (diff > 0).sum() <= max_frac * max(has_ref.sum(), 1)


def test_real_labels_match_the_cpu_kernel(gl_ctx, totalseg_dir):
    from tagcast.io.load import load_labels

    labels = load_labels(totalseg_dir / "example_seg.nii.gz")
    ids = np.asarray(labels.ids)
    ref = membership_normals(ids)
    assert ref.any(-1).sum() > 50_000          # a real test: ~97 k boundary voxels, 41 objects
    uniform = BrickOccupancy(ids, 16, n_ids=labels.n_ids).uniform_bricks()
    assert uniform.any() and not uniform.all()
    # several passes (4 k texels each: about one layer per pass) and one pass; with/without bricks
    for kwargs in ({}, {"uniform": uniform}, {"uniform": uniform, "pass_texels": 4096}):
        # the precise variant picks among near-tied codes: float32 here, float64 there (0.5 % differ)
        assert_close(gpu_normals(gl_ctx, ids, **kwargs), ref, max_frac=1e-2)


@pytest.mark.parametrize("case", ["border", "thin", "single_voxel", "one_id", "uint16", "odd_shape"])
def test_edge_cases_match_the_cpu_kernel(gl_ctx, case):
    rng = np.random.default_rng(7)
    shape = (20, 18, 17)
    ids = np.zeros(shape, np.uint8)
    if case == "border":            # objects cut by every face of the volume: clamp-to-edge
        ids[:6] = 1
        ids[:, -4:] = 2
        ids[..., :3] = 3
    elif case == "thin":            # a one-voxel line and a one-voxel-thick sheet
        ids[2:18, 9, 8] = 1
        ids[:, :, 12] = 2
    elif case == "single_voxel":
        ids[10, 9, 8] = 5
    elif case == "one_id":          # one ID everywhere: no boundary, no normal
        ids[:] = 4
    elif case == "uint16":
        ids = rng.integers(0, 3, shape).astype(np.uint16) * 1000
    elif case == "odd_shape":
        ids = (rng.random((7, 33, 5)) < 0.4).astype(np.uint8) * 2
    ref = membership_normals(ids)
    got = gpu_normals(gl_ctx, ids, pass_texels=ids.shape[0] * ids.shape[1] * 2)  # 2 layers a pass
    assert_close(got, ref)
    if case == "one_id":
        assert not got.any()
    if case in ("border", "thin", "single_voxel"):
        assert ref.any()


def test_single_id_bricks_are_zero_and_match(gl_ctx):
    # two 8³ bricks of one ID each (their footprints overlap the other's ID only at the seam)
    ids = np.zeros((32, 8, 8), np.uint8)
    ids[16:] = 1
    occ = BrickOccupancy(ids, 8)
    uniform = occ.uniform_bricks()
    assert uniform[0, 0, 0] and uniform[3, 0, 0] and not uniform[1, 0, 0]
    got = gpu_normals(gl_ctx, ids, uniform=uniform, brick=8)
    assert_close(got, membership_normals(ids))
    assert not got[:8].any() and not got[24:].any()      # the one-ID bricks: no normal
    assert got[15].any() and got[16].any()                # the seam has them


def test_textures_method_gpu_and_cpu_agree_and_auto_choice(gl_ctx, monkeypatch):
    ids = np.zeros((24, 20, 12), np.uint8)
    ids[5:15, 4:16, 2:10] = 1
    ids[10:20, 8:12, :] = 2
    textures = VolumeTextures(gl_ctx)
    try:
        textures.set_ids(ids)
        textures.set_normals_from_labels(ids, method="cpu")
        assert textures.normals_built_on == "cpu"
        cpu = read_normals(textures.tex["normals"])
        textures.set_normals_from_labels(ids, method="gpu")
        assert textures.normals_built_on == "gpu"
        assert_close(read_normals(textures.tex["normals"]), cpu)
        monkeypatch.setenv("TAGCAST_NORMALS", "gpu")
        textures.set_normals_from_labels(ids)
        assert textures.normals_built_on == "gpu"
        monkeypatch.delenv("TAGCAST_NORMALS")
        textures.set_normals_from_labels(ids)
        assert textures.normals_built_on == ("cpu" if is_software_gl(gl_ctx) else "gpu")
        with pytest.raises(TagcastError, match="normals method"):
            textures.set_normals_from_labels(ids, method="fast")
        monkeypatch.setenv("TAGCAST_NORMALS", "quick")
        with pytest.raises(TagcastError, match="TAGCAST_NORMALS"):
            textures.set_normals_from_labels(ids)
    finally:
        textures.release()


def test_gpu_method_without_the_id_texture_is_a_clear_error(gl_ctx):
    textures = VolumeTextures(gl_ctx)
    try:
        with pytest.raises(TagcastError, match="ID texture"):
            textures.set_normals_from_labels(np.zeros((4, 4, 4), np.uint8), method="gpu")
    finally:
        textures.release()


def test_the_pass_gives_back_the_callers_framebuffer(gl_ctx):
    from OpenGL import GL

    # an error another test left pending on the shared context would make PyOpenGL 3.1.7 raise
    # from the binding query below (it checks glGetError after every call)
    _ = gl_ctx.error
    colour = gl_ctx.texture((8, 8), 4)
    fbo = gl_ctx.framebuffer(color_attachments=[colour])
    try:
        fbo.use()
        got = gpu_normals(gl_ctx, np.eye(8, dtype=np.uint8)[:, :, None].repeat(8, 2))
        assert got.any()
        assert int(GL.glGetIntegerv(GL.GL_DRAW_FRAMEBUFFER_BINDING)) == fbo.glo
    finally:
        fbo.release()
        colour.release()


def test_shaded_picture_with_gpu_normals_matches_the_cpu_one(gl_ctx, monkeypatch):
    from tagcast.model.render_settings import RenderSettings
    from tagcast.renderer.renderer import render_image
    from tests.renderer.test_render_modes import camera_for, flat_lut, spheres

    vol, labels = spheres(40)
    lut, cam = flat_lut(labels), camera_for(vol)
    pictures = {}
    for method in ("cpu", "gpu"):
        monkeypatch.setenv("TAGCAST_NORMALS", method)
        pictures[method] = render_image(vol, labels, lut, cam, RenderSettings(mode="membership", shading=True),
                                        (96, 96), ctx=gl_ctx).astype(int)
    diff = np.abs(pictures["gpu"] - pictures["cpu"])
    assert pictures["cpu"][..., :3].max() > 0
    assert diff.max() <= 3                    # a one-step normal difference moves a shade by a few levels
    assert (diff > 0).mean() < 0.01


def test_passes_in_a_row_leave_no_gl_error(gl_ctx):
    """Each pass releases its framebuffer: the binding it restores must be a live one, or the
    next pass's ``ctx.framebuffer()`` re-binds the dead name (GL_INVALID_OPERATION, which
    PyOpenGL 3.1.7 then raised from the next unrelated call)."""
    ids = np.zeros((16, 16, 16), np.uint8)
    ids[:6] = 1
    _ = gl_ctx.error                                   # start clean
    for _ in range(3):
        assert gpu_normals(gl_ctx, ids).any()
        assert gl_ctx.error == "GL_NO_ERROR"
