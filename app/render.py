"""The tagged volume renderer: Volume + labels + LUT + camera + settings → a frame.

The same :class:`VolumeRenderer` draws into the glfw window (``ctx.screen``) and into a headless
EGL framebuffer (:func:`render_image`), so screenshot tests exercise the real shaders.

Per frame the renderer compares the LUT model's per-compact-ID arrays with what it uploaded
last and re-uploads only what changed (the LUT model has no events): a colour edit uploads only the
LUT texture; a focus or alpha change the LUT and the brick-visibility texture; a mode/ramp edit the
small per-object texture.  The ID volume is uploaded only by :meth:`VolumeRenderer.set_labels`
(optionally just a region), the intensity volume only by :meth:`VolumeRenderer.set_volume`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import OrbitCamera
from .errors import TagcastError
from .labels import LabelVolume
from .lut import LookupTable
from .render_settings import RenderSettings
from .volume import Volume


@dataclass
class FrameStats:
    """What one :meth:`VolumeRenderer.render` call cost.

    ``wall_ms``: wall-clock time of the draw incl. ``glFinish``; ``cpu_ms``: process CPU time of
    the same span (llvmpipe renders on CPU threads, so this is the stable cost figure);
    ``samples``: total raymarch samples taken (None unless ``renderer.measure_samples``);
    ``samples_in_objects``: of those, samples that landed in a visible object (the floor skipping
    can approach); ``skipped_fraction``: share of the step grid jumped over by brick skipping
    (None unless measured); ``size``: (width, height) actually raymarched.
    """

    wall_ms: float
    cpu_ms: float
    samples: int | None
    skipped_fraction: float | None
    size: tuple[int, int]
    samples_in_objects: int | None = None


class VolumeRenderer:
    """GPU resources and the raymarch pass for one volume (+ optional labels).

    ``upload_counts`` maps texture name (``intensity``, ``ids``, ``lut``, ``objects``,
    ``bricks``, ``tf``) to ``{"bytes": int, "calls": int}`` since creation.
    """

    def __init__(self, ctx):
        raise NotImplementedError

    def set_volume(self, volume: Volume, labels: LabelVolume | None = None) -> None:
        """Upload a new intensity volume (and labels, if given); replaces and releases old textures."""
        raise NotImplementedError

    def set_labels(self, labels: LabelVolume, region: tuple[slice, slice, slice] | None = None) -> None:
        """Upload labels; with ``region`` only that (x, y, z) block of the ID texture is written."""
        raise NotImplementedError

    def render(self, fbo, viewport: tuple[int, int, int, int], camera: OrbitCamera, lut: LookupTable,
               settings: RenderSettings) -> FrameStats:
        """Draw one frame into ``fbo`` at ``viewport`` (x, y, w, h; GL bottom-left origin)."""
        raise NotImplementedError

    def pick(self, x: int, y: int) -> int | None:
        """FILE label value under pixel (x, y) of the last render's viewport (top-left origin)."""
        raise NotImplementedError

    def release(self) -> None:
        """Release every GL object this renderer owns."""
        raise NotImplementedError


def render_image(volume: Volume, labels: LabelVolume | None, lut: LookupTable, camera: OrbitCamera,
                 settings: RenderSettings, size=(512, 512), *, ctx=None) -> np.ndarray:
    """Render one frame headlessly; returns (H, W, 4) uint8 RGBA with row 0 the TOP of the picture."""
    raise NotImplementedError
