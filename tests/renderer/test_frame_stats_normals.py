"""``FrameStats.wall_ms`` / ``cpu_ms`` are the draw's own cost: the lazy rebuild of the surface
normals after a label change is reported apart (``normals_wall_ms`` / ``normals_cpu_ms``), so a
frame budget computed from the draw is not inflated by one edit's normals (issue 23, item 3)."""

import numpy as np

from tagcast.model.render_settings import RenderSettings
from tagcast.renderer import renderer as renderer_module
from tagcast.renderer.renderer import OffscreenRenderer

from tests.renderer.test_render_modes import camera_for, flat_lut, spheres


def test_the_normals_rebuild_is_timed_apart_from_the_draw(gl_ctx, monkeypatch):
    vol, labels = spheres(24)
    lut = flat_lut(labels, alpha=0.6)
    cam = camera_for(vol, azimuth=25, elevation=15)
    shaded = RenderSettings(mode="membership", shading=True)
    with OffscreenRenderer(vol, labels, (32, 32), ctx=gl_ctx) as off:
        real = off.renderer._sync_normals
        fake_now = [0.0]

        def slow_normals():
            real()
            fake_now[0] += 5.0        # the rebuild "takes" 5 s on the fake clock

        monkeypatch.setattr(off.renderer, "_sync_normals", slow_normals)
        monkeypatch.setattr(renderer_module.time, "perf_counter",
                            lambda: fake_now[0])
        off.frame(cam, lut, shaded)
        first = off.last_stats
        assert first.normals_wall_ms == 5000.0       # the rebuild, reported apart
        assert first.wall_ms == 0.0                  # the draw itself took no fake time
        off.frame(cam, lut, shaded)
        assert off.last_stats.normals_wall_ms is None    # nothing to rebuild the second time
        assert off.last_stats.normals_cpu_ms is None
        img = off.read()
    assert np.any(img[..., :3])
