"""Frame timing on a turning camera: the one measurement behind ``tagcast render --bench`` and
``benchmarks/render_bench.py``.

Frames are timed first (sample counting off, so it cannot slow them), then the same views are
rendered again with sample counting on to report samples per frame and the skipped fraction.
"""

from __future__ import annotations

import numpy as np


def measure_turntable(renderer, fbo, size, cam, lut, settings, frames: int) -> dict:
    """Median CPU/wall ms per frame over ``frames`` views turning 360°, then samples on them.

    ``renderer`` is a :class:`tagcast.renderer.renderer.VolumeRenderer` with its volume set; ``fbo`` a
    framebuffer of ``size`` (w, h).  The camera's azimuth is restored afterwards.  Returns
    ``cpu_ms``, ``wall_ms``, ``samples``, ``in_objects`` and ``skipped`` (medians).
    """
    w, h = size
    az0 = cam.azimuth
    saved = renderer.measure_samples
    try:
        renderer.measure_samples = False
        renderer.render(fbo, (0, 0, w, h), cam, lut, settings)  # warm-up: compile + uploads
        timed, counted = [], []
        for stats_list, counting in ((timed, False), (counted, True)):
            renderer.measure_samples = counting
            for i in range(frames):
                cam.azimuth = az0 + 360.0 * i / frames
                stats_list.append(renderer.render(fbo, (0, 0, w, h), cam, lut, settings))
    finally:
        renderer.measure_samples = saved
        cam.azimuth = az0
    return {"cpu_ms": float(np.median([s.cpu_ms for s in timed])),
            "wall_ms": float(np.median([s.wall_ms for s in timed])),
            "samples": float(np.median([s.samples for s in counted])),
            "in_objects": float(np.median([s.samples_in_objects for s in counted])),
            "skipped": float(np.median([s.skipped_fraction for s in counted]))}
