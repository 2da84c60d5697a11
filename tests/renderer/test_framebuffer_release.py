"""Releasing the framebuffer moderngl last bound leaves a live one bound (issue 23, item 3):
moderngl re-binds its last framebuffer after making a new one, and a dead name there was a
GL_INVALID_OPERATION that PyOpenGL (the ImGui renderer) raised later — the headless UI read
moderngl's error first to hide it."""

from tagcast.model.render_settings import RenderSettings
from tagcast.renderer.context import release_framebuffer
from tagcast.renderer.renderer import OffscreenRenderer

from tests.renderer.test_render_modes import camera_for, flat_lut, spheres


def _new_framebuffer_error(ctx) -> str:
    tex = ctx.texture((4, 4), 4)
    fbo = ctx.framebuffer(color_attachments=[tex])
    error = ctx.error
    release_framebuffer(fbo)
    tex.release()
    return error


def test_a_released_bound_framebuffer_leaves_no_gl_error(gl_ctx):
    _ = gl_ctx.error                        # start clean (another test may have left one)
    tex = gl_ctx.texture((4, 4), 4)
    fbo = gl_ctx.framebuffer(color_attachments=[tex])
    fbo.use()
    release_framebuffer(fbo)
    tex.release()
    assert _new_framebuffer_error(gl_ctx) == "GL_NO_ERROR"


def test_an_offscreen_renderer_released_after_drawing_leaves_no_gl_error(gl_ctx):
    _ = gl_ctx.error
    vol, labels = spheres(16)
    with OffscreenRenderer(vol, labels, (16, 16), ctx=gl_ctx) as off:
        off.frame(camera_for(vol), flat_lut(labels), RenderSettings(mode="membership"))
    assert gl_ctx.error == "GL_NO_ERROR"
    assert _new_framebuffer_error(gl_ctx) == "GL_NO_ERROR"
    # and a renderer whose offscreen target is replaced (a new size) mid-way
    with OffscreenRenderer(vol, labels, (16, 16), ctx=gl_ctx) as off:
        lut, cam = flat_lut(labels), camera_for(vol)
        off.frame(cam, lut, RenderSettings(mode="membership"))
        off.frame(cam, lut, RenderSettings(mode="membership", resolution_scale=0.5))
        assert _new_framebuffer_error(gl_ctx) == "GL_NO_ERROR"
