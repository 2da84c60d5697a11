"""The raymarch program cache is bounded (issue 14: 160 settings combinations built 144 programs
of ~2.15 MB each, RSS +310 MB) and the frame size is checked against the GL limits up front."""

from __future__ import annotations

import itertools

import pytest

from tagcast.errors import TagcastError
from tagcast.model.camera import OrbitCamera
from tagcast.model.render_settings import RenderSettings
from tests.viewer.test_actions import synthetic_scene


def test_program_cache_is_an_lru_that_releases_what_it_drops(gl_ctx):
    from tagcast.renderer.renderer import VolumeRenderer

    vol, labels, lut = synthetic_scene()
    r = VolumeRenderer(gl_ctx)
    r.MAX_PROGRAMS = 4
    r.set_volume(vol, labels)
    tex = gl_ctx.texture((32, 32), 4)
    fbo = gl_ctx.framebuffer(color_attachments=[tex])
    cam = OrbitCamera.framing(vol.affine, vol.data.shape)
    combos = list(itertools.product(("nearest", "snap", "membership"), (True, False), (True, False)))
    made, dropped = [], []

    try:
        for mode, shading, skip in combos:
            before = dict(r._programs)
            r.render(fbo, (0, 0, 32, 32), cam, lut, RenderSettings(mode=mode, shading=shading, skip=skip))
            assert len(r._programs) <= 4 and len(r._vaos) == len(r._programs)
            made += [p for k, p in r._programs.items() if k not in before]
            dropped += [p for k, p in before.items() if k not in r._programs]
        assert len(made) == len(combos) and len(dropped) == len(combos) - 4
        # moderngl marks a released program's handle invalid
        assert all(_released(p) for p in dropped) and not any(_released(p) for p in r._programs.values())
        # the most recently used variant survives; using it again compiles nothing
        last = next(reversed(r._programs))
        n = len(made)
        mode, shading, skip = combos[-1]
        r.render(fbo, (0, 0, 32, 32), cam, lut, RenderSettings(mode=mode, shading=shading, skip=skip))
        assert next(reversed(r._programs)) == last and len(made) == n
    finally:
        fbo.release()
        tex.release()
        r.release()


def _released(prog) -> bool:
    return type(prog.mglo).__name__ == "InvalidObject"


@pytest.mark.parametrize("size", [(16384, 16384), (8193, 8192), (16385, 16)])
def test_frame_sizes_the_gl_cannot_draw_are_refused_up_front(gl_ctx, size):
    from tagcast.renderer.renderer import check_frame_size

    with pytest.raises(TagcastError, match="frame size"):
        check_frame_size(gl_ctx, *size)


def test_frame_sizes_within_the_limits_pass(gl_ctx):
    from tagcast.renderer.renderer import check_frame_size

    check_frame_size(gl_ctx, 512, 512)
    check_frame_size(gl_ctx, 8192, 8192)
