"""The tagged volume renderer: Volume + labels + LUT + camera + settings → a frame.

The same :class:`VolumeRenderer` draws into the glfw window (``ctx.screen``) and into a headless
EGL framebuffer (:func:`render_image`), so screenshot tests exercise the real shaders
(``shaders/raymarch.frag.glsl`` explains the technique).

Per frame the renderer compares the LUT model's per-compact-ID arrays with what it uploaded
last and re-uploads only what changed (the LUT model has no events): a colour edit uploads only the
``lut`` texture; a focus or alpha change the ``lut`` and the ``bricks`` texture; a mode/ramp edit
the small ``objects`` texture.  The ID volume is uploaded only by :meth:`VolumeRenderer.set_labels`
(optionally just a region), the intensity volume only by :meth:`VolumeRenderer.set_volume`.

Each frame is raymarched into an offscreen target (colour + an RGBA32UI "info" attachment holding
first visible ID, samples, samples inside objects, samples skipped per pixel) and then stretched
into the caller's framebuffer; that is what makes picking, the cost figures and
``resolution_scale`` possible without touching the caller's framebuffer format.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass

import numpy as np

from tagcast.model.camera import OrbitCamera
from tagcast.errors import TagcastError
from tagcast.model.labels import LabelVolume
from tagcast.model.lut import LookupTable
from tagcast.model.render_settings import RenderSettings, default_transfer_function_for
from tagcast.renderer.shader_source import shader_source
from tagcast.model.volume import Volume

TF_SIZE = 256
UNITS = {"intensity": 0, "ids": 1, "lut": 2, "objects": 3, "bricks": 4, "tf": 5, "normals": 6}
_SAMPLERS = {f"u_{name}": unit for name, unit in UNITS.items()}
_SAMPLERS["u_page"] = 7   # the brick cache's page table (tagcast.renderer.virtual_bricks)


@dataclass
class FrameStats:
    """What one :meth:`VolumeRenderer.render` call cost.

    ``wall_ms``: wall-clock time of the draw incl. ``glFinish``; ``cpu_ms``: process CPU time of
    the same span (llvmpipe renders on CPU threads, so this is the stable cost figure) — both
    without the lazy rebuild of the surface normals after a label change, which a frame may do
    first: that is ``normals_wall_ms`` / ``normals_cpu_ms`` (None when the frame rebuilt none);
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
    normals_wall_ms: float | None = None
    normals_cpu_ms: float | None = None


def transfer_table(points, lo: float, hi: float, n: int = TF_SIZE) -> np.ndarray:
    """(n, 4) float32 table of the piecewise-linear TF ``points`` over normalised intensity.

    ``points`` are ``(value, r, g, b, a)`` in data units; entry i is the TF at the data value
    ``lo + i/(n-1) · (hi - lo)`` (the intensity texture stores data mapped to [0, 1] the same way).
    """
    pts = np.asarray(points, np.float64)
    xs = lo + np.linspace(0.0, 1.0, n) * ((hi - lo) if hi > lo else 1.0)
    out = np.empty((n, 4), np.float32)
    for c in range(4):
        out[:, c] = np.interp(xs, pts[:, 0], pts[:, c + 1])
    return out


def _mat(m: np.ndarray) -> bytes:
    """Row-major numpy matrix → column-major float32 bytes for a GLSL mat uniform."""
    return np.ascontiguousarray(np.asarray(m, np.float32).T).tobytes()


class VolumeRenderer:
    """GPU resources and the raymarch pass for one volume (+ optional labels).

    ``upload_counts`` maps texture name (``intensity``, ``ids``, ``lut``, ``objects``,
    ``bricks``, ``tf``) to ``{"bytes": int, "calls": int}`` since creation.
    Set ``measure_samples = True`` to have :meth:`render` read the per-pixel sample counts back
    (a full-frame integer readback; off by default for the window).  ``brick_size``: the bricks
    of the intensity ranges and the normals' uniform-brick test; ``skip_cell``: the edge of the
    empty-space skipping cells (a power of two dividing ``brick_size``; None: chosen per volume,
    :func:`tagcast.renderer.skip_cells.skip_cell_size`).
    """

    def __init__(self, ctx, *, brick_size: int = 16, skip_cell: int | None = None):
        from tagcast.renderer.textures import VolumeTextures

        self.ctx = ctx
        self.brick_size = int(brick_size)
        # empty-space skipping walks a finer grid of cells (tagcast.renderer.skip_cells); None:
        # chosen per volume by skip_cell_size
        if skip_cell is not None and (skip_cell < 1 or skip_cell & (skip_cell - 1) or self.brick_size % skip_cell):
            raise TagcastError(f"skip_cell must be a power of two that divides the brick size "
                               f"{self.brick_size}, got {skip_cell}")
        self._skip_cell_request = skip_cell
        self.skip_cell = None
        self._cells = None
        self.textures = VolumeTextures(ctx)
        self.upload_counts = self.textures.upload_counts
        self.measure_samples = False
        self.volume: Volume | None = None
        self.labels: LabelVolume | None = None
        self._occupancy = None
        self._range = (0.0, 1.0)
        self._programs: dict = {}
        self._upscale = None
        self._vaos: dict = {}
        self._target = None          # (fbo, colour tex, info tex, (w, h))
        self._last_vis_key = None
        self._last_view = None       # (viewport, internal size) of the last render, for pick()
        self._normals_dirty = True   # True: rebuild all; list: regions to rebuild; False: current
        # a VirtualBricks (tagcast.renderer.virtual_bricks): when set, IDs, normals and intensity
        # are read through its page table and atlases instead of the whole-volume textures
        self.virtual = None
        # (level-0 shape, affine) when the cache's grid is not this renderer's volume's
        # (tagcast.renderer.zoom_cache): rays march in it, without the coarse skip cells
        self.virtual_geometry = None
        self._released = False

    # ---- data ----------------------------------------------------------------------------
    def set_volume(self, volume: Volume, labels: LabelVolume | None = None, *, staged=None) -> None:
        """Upload a new intensity volume (and labels, if given); replaces and releases old textures.

        ``staged``: the complete :class:`~tagcast.renderer.staging.StagedVolume` of these
        (from :meth:`stage_volume`), whose textures are installed instead of uploaded."""
        if volume.is_2d or np.asarray(volume.data).ndim != 3:
            raise TagcastError(f"the renderer needs a 3D scalar volume, got shape {np.shape(volume.data)}",
                               path=volume.path)
        from tagcast.renderer.context import gl_limits
        from tagcast.io.gl_limits import check_gl_texture_size

        # here, not in each caller: the window, the CLI and the API all reach the GPU through this
        check_gl_texture_size(volume.data.shape, gl_limits(self.ctx)["max_3d"], path=volume.path)
        lo, hi = volume.value_range()
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise TagcastError("the volume holds NaN or infinite values; fix or mask them first",
                               path=volume.path)
        self._range = (lo, hi if hi > lo else lo + 1.0)
        self._default_tf = default_transfer_function_for(volume)
        if staged is not None:
            self.textures.install("intensity")
        else:
            self.textures.set_intensity(volume.data, *self._range)
        self._set_skip_cell(volume.data.shape)
        self._intensity_ranges = None  # per-brick ranges: built on the first frame that needs them
        self._last_vis_key = None
        self.volume = volume
        self.textures.forget("objects")  # ramps are normalised by the range
        self.textures.forget("tf")
        if labels is not None:
            self.set_labels(labels, staged=staged)
        elif self.labels is not None and self.labels.ids.shape != volume.data.shape:
            self.labels = None
            self._occupancy = None
            self._cells = None

    def stage_volume(self, volume: Volume, labels: LabelVolume | None = None, *, occupancy=None,
                     cells=None, zero_normals: bool = False):
        """Begin a :meth:`set_volume` of ``volume`` (and ``labels``) spread over frames.

        Returns a :class:`~tagcast.renderer.staging.StagedVolume`: call its ``step(ms)`` once
        per frame (it fills the new textures slab by slab for about that long while the
        textures held now keep drawing — both sets are on the GPU meanwhile), then its
        ``commit()``, after which the renderer holds exactly what ``set_volume(volume, labels)``
        gives.  ``occupancy`` / ``cells``: the labels' brick occupancy and skip cells if already
        built (off the GL thread); ``zero_normals``: install an all-zero normal texture and mark
        nothing for rebuilding (regions are patched later by ``set_labels(region)``).
        """
        from tagcast.renderer.staging import StagedVolume

        return StagedVolume(self, volume, labels, occupancy=occupancy, cells=cells,
                            zero_normals=zero_normals)

    def set_labels(self, labels: LabelVolume, region: tuple[slice, slice, slice] | None = None,
                   *, staged=None) -> None:
        """Upload labels; with ``region`` only that (x, y, z) block of the ID texture is written.

        ``labels.ids`` must already hold the edit; ``region`` tells which block changed (the brick
        occupancy of the touching bricks is recomputed too).  ``staged``: see :meth:`set_volume`.
        """
        if self.volume is None:
            raise TagcastError("set_volume must come before set_labels")
        ids = np.asarray(labels.ids)
        if ids.shape != self.volume.data.shape:
            raise TagcastError(f"labels are {ids.shape} but the volume is {self.volume.data.shape}; "
                               "they must be on the same voxel grid", path=labels.path)
        if region is not None and len(region) != 3:
            raise TagcastError(f"a label region needs 3 slices (x, y, z), got {region!r}")
        partial = (region is not None and self.labels is not None and self._occupancy is not None
                   and self.labels.ids.shape == ids.shape and self.labels.ids.dtype == ids.dtype)
        if staged is not None:
            self.textures.install("ids")
        else:
            self.textures.set_ids(ids, region if partial else None)
        if staged is not None:
            self._occupancy, self._cells = staged.occupancy, staged.cells
        elif partial:
            self._occupancy.update(ids, region)
            if self._cells is not None:  # else built from the edited labels on the next frame
                self._cells.update(ids, region)
        else:
            from tagcast.renderer.occupancy_cache import occupancy_and_cells

            # one pass over the labels for both (the occupancy is also cached per level)
            self._occupancy, self._cells = occupancy_and_cells(labels, ids, self.brick_size, self.skip_cell)
        self.labels = labels
        self._last_vis_key = None  # occupancy changed: recompute visibility next frame
        if staged is not None and "normals" in self.textures.staged:
            self.textures.forget("bricks")
            self.textures.install("normals")
            self._normals_dirty = False   # zero normals: patched region by region from here on
        elif not partial or staged is not None:
            self.textures.forget("bricks")
            self._normals_dirty = True
        elif self._normals_dirty is not True:
            # the normal kernel reaches two voxels past the edited block
            grown = tuple(slice(max(s.indices(n)[0] - 2, 0), min(s.indices(n)[1] + 2, n))
                          for s, n in zip(region, ids.shape))
            self._normals_dirty = (self._normals_dirty or []) + [grown]

    def _sync_normals(self):
        """Build (or patch) the membership-normal texture; lazily, only when shading needs it."""
        from tagcast.renderer.normals import membership_normals

        if self._normals_dirty is False or self.labels is None:
            return
        ids = self.labels.ids
        if self._normals_dirty is True or "normals" not in self.textures.tex:
            uniform = None if self._occupancy is None else self._occupancy.uniform_bricks()
            self.textures.set_normals_from_labels(ids, uniform=uniform, brick=self.brick_size)
        else:
            for region in self._normals_dirty:
                self.textures.set_normals(membership_normals(ids, region), region, shape=ids.shape)
        self._normals_dirty = False

    # ---- per-frame uploads -----------------------------------------------------------------
    def _sync_tables(self, lut: LookupTable, settings: RenderSettings, tagged: bool):
        lo, hi = self._range
        focus = None
        self._mode_defines = {}
        if self.labels is not None:
            values = self.labels.values
            rgba, focus, modes, ramps = self._lut_arrays(lut, values)
            rgba[~focus, 3] = 0.0          # focus travels in the LUT alpha
            if settings.mode != "rgba":
                # alpha per voxel-length step → per actual step, once here instead of per sample
                rgba[:, 3] = 1.0 - np.power(1.0 - np.clip(rgba[:, 3], 0, 1), settings.step)
                rgba[focus & (rgba[:, 3] <= 0), 3] = np.float32(1e-7)  # tiny, still "in focus"
            self.textures.set_table("lut", rgba)
            props = np.zeros((len(values), 4), np.float32)
            props[:, 0] = modes
            has = ramps[:, 1] > ramps[:, 0]
            props[:, 1] = (ramps[:, 0] - lo) / (hi - lo)
            props[:, 2] = (ramps[:, 1] - lo) / (hi - lo)
            props[:, 3] = has
            props[~has, 1:3] = 0.0
            self.textures.set_table("objects", props)
            used = set(props[focus, 0].astype(int).tolist())
            from tagcast.model.lut import OBJECT_MODES

            self._mode_defines = {f"HAS_{m.upper()}": (i in used) for i, m in enumerate(OBJECT_MODES)}
            self._mode_defines["HAS_RAMP"] = bool((has & focus).any())
            present = np.zeros(len(values), bool)
            present[np.asarray(self._occupancy.ids) if self._occupancy is not None else []] = True
            self._mode_defines["FOCUS_MAP"] = bool((present[1:] & ~focus[1:]).any())
        else:
            self.textures.set_table("lut", np.zeros((1, 4), np.float32))
            self.textures.set_table("objects", np.zeros((1, 4), np.float32))
        tf_alpha = None
        if not tagged or settings.context:
            tf = settings.transfer_function or self._default_tf
            table = transfer_table(tf, lo, hi)
            table[:, 3] = 1.0 - np.power(1.0 - np.clip(table[:, 3], 0, 1), settings.step)
            self.textures.set_tf(table)
            tf_alpha = table[:, 3] * (settings.context_opacity if tagged else 1.0)
        elif "tf" not in self.textures.tex:
            self.textures.set_tf(np.zeros((TF_SIZE, 4), np.float32))
        # Skipping: tagged modes skip bricks without a visible object (and, with context, where the
        # transfer function is also transparent over the brick's intensity range); the baseline
        # skips bricks where the transfer function is transparent (classic empty-space skipping).
        skip = settings.skip and (self._occupancy is not None or not tagged)
        if skip:
            from tagcast.renderer.bricks import transfer_visible

            tf_vis = None if tf_alpha is None else transfer_visible(self._brick_ranges(), tf_alpha)
            key = (tagged, None if focus is None else focus.tobytes(),
                   None if tf_vis is None else tf_vis.tobytes())
            if key != self._last_vis_key:
                from tagcast.renderer.bricks import with_empty_distance

                self.textures.set_bricks(with_empty_distance(self._skip_codes(tagged, focus, tf_vis)))
                self._last_vis_key = key
        elif "bricks" not in self.textures.tex:
            self.textures.set_bricks(np.ones((1, 1, 1), np.uint32))
        return skip

    def _set_skip_cell(self, shape) -> None:
        from tagcast.renderer.skip_cells import skip_cell_size

        cell = self._skip_cell_request or skip_cell_size(shape, self.brick_size)
        if cell != self.skip_cell:
            self.skip_cell = int(cell)
            self._cells = None
            self._last_vis_key = None

    def _skip_unit(self, tagged: bool) -> int:
        """Edge in voxels of the skip grid a frame walks: the fine cells for the tagged modes,
        the bricks of intensity ranges for the baseline.  The baseline's visibility is known per
        brick only: spread over the cells it gave the same samples but shorter jumps, a larger
        code texture and the sub-cell test at every sample (A/B at 256³: 239 vs 212 ms CPU)."""
        return self.skip_cell if tagged else self.brick_size

    def _skip_codes(self, tagged: bool, focus, tf_vis) -> np.ndarray:
        """Per-cell skip codes (before the distance coding): the visible IDs of each cell's
        footprint, with the context the brick-level transfer-function visibility spread over
        the cells; for the baseline the transfer-function visibility on the brick grid itself."""
        from tagcast.renderer.skip_cells import bricks_to_cells, cell_grid, visible_codes

        if not tagged:
            return visible_codes(tf_vis)
        grid = cell_grid(self.volume.data.shape, self.skip_cell)
        also = None if tf_vis is None else bricks_to_cells(tf_vis, self.brick_size, self.skip_cell, grid)
        if self._cells is None:
            from tagcast.renderer.skip_cells import SkipCells

            self._cells = SkipCells(self.labels.ids, self.skip_cell, n_ids=self.labels.n_ids)
        return self._cells.codes(focus, also)

    def _brick_ranges(self):
        """Per-brick intensity ranges (a full pass over the volume), only for the baseline and
        the context — a tagged frame without context never needs them."""
        if self._intensity_ranges is None:
            from tagcast.renderer.bricks import intensity_ranges

            self._intensity_ranges = intensity_ranges(self.volume.data, *self._range,
                                                      brick=self.brick_size)
        return self._intensity_ranges

    def _lut_arrays(self, lut: LookupTable, values):
        """The LUT model's per-compact-ID arrays (copies).

        Up to 4096 IDs they are rebuilt every frame (about a millisecond), so any edit is seen.
        Beyond that, building them in Python costs tens of ms, so they are cached by
        ``(lut, lut.revision, len(lut.entries))`` — edits through LookupTable's methods bump the
        revision; code that mutates entries directly must bump it too.
        """
        key = (id(lut), lut.revision, len(lut.entries), id(values), len(values))
        if len(values) <= 4096 or getattr(self, "_lut_key", None) != key:
            self._lut_cache = (lut.rgba_array(values), lut.focus_array(values), lut.mode_array(values),
                               lut.ramp_array(values))
            self._lut_key = key
        return tuple(a.copy() for a in self._lut_cache)

    # ---- GL objects --------------------------------------------------------------------------
    #: raymarch program variants kept compiled, least recently used released first (issue 14's
    #: stress test: 160 settings combinations built 144 programs of ~2.15 MB each on llvmpipe)
    MAX_PROGRAMS = 16

    def _program(self, defines: tuple):
        prog = self._programs.pop(defines, None)
        if prog is not None:
            self._programs[defines] = prog  # most recently used goes last (dicts keep order)
        else:
            self._evict_programs(self.MAX_PROGRAMS - 1)
            try:
                prog = self.ctx.program(vertex_shader=shader_source("fullscreen.vert.glsl"),
                                        fragment_shader=shader_source("raymarch.frag.glsl", dict(defines)))
            except Exception as err:  # a driver compile error is a bug, but say which variant
                raise TagcastError(f"the raymarch shader failed to compile for {dict(defines)}: "
                                   f"{' '.join(str(err).split())[:400]}") from None
            for name, unit in _SAMPLERS.items():
                if name in prog:
                    prog[name].value = unit
            self._programs[defines] = prog
            self._vaos[defines] = self.ctx.vertex_array(prog, [])
        return prog, self._vaos[defines]

    def _evict_programs(self, keep: int) -> None:
        """Release the least recently used programs (and their VAOs) until ``keep`` remain."""
        while len(self._programs) > max(keep, 0):
            oldest = next(iter(self._programs))
            self._vaos.pop(oldest).release()
            self._programs.pop(oldest).release()

    def _upscale_pass(self):
        if self._upscale is None:
            prog = self.ctx.program(vertex_shader=shader_source("fullscreen.vert.glsl"),
                                    fragment_shader=shader_source("upscale.frag.glsl"))
            prog["u_image"].value = 0
            self._upscale = (prog, self.ctx.vertex_array(prog, []))
        return self._upscale

    def _offscreen(self, w: int, h: int):
        if self._target is not None and self._target[3] == (w, h):
            return self._target
        self._release_target()
        colour = self.ctx.texture((w, h), 4, dtype="f1")
        colour.filter = (self.ctx.LINEAR, self.ctx.LINEAR)
        colour.repeat_x = colour.repeat_y = False
        info = self.ctx.texture((w, h), 4, dtype="u4")
        info.filter = (self.ctx.NEAREST, self.ctx.NEAREST)
        fbo = self.ctx.framebuffer(color_attachments=[colour, info])
        self._target = (fbo, colour, info, (w, h))
        return self._target

    def _release_target(self):
        if self._target is not None:
            from tagcast.renderer.context import release_framebuffer

            release_framebuffer(self._target[0])   # a live framebuffer stays bound
            for obj in self._target[1:3]:
                obj.release()
            self._target = None

    # ---- the frame ---------------------------------------------------------------------------
    def reads_stored_normals(self, settings: RenderSettings) -> bool:
        """Whether a frame with ``settings`` shades from the stored membership-normals texture
        (tagged, shaded or with contour objects as of the last frame, ``normals_from`` =
        ``membership``) — the frames that ``membership_computed`` would draw exactly."""
        needs = settings.shading or self._mode_defines.get("HAS_CONTOUR", False)
        return settings.mode != "baseline" and bool(needs) and settings.normals_from == "membership"

    def render(self, fbo, viewport: tuple[int, int, int, int], camera: OrbitCamera, lut: LookupTable,
               settings: RenderSettings) -> FrameStats:
        """Draw one frame into ``fbo`` at ``viewport`` (x, y, w, h; GL bottom-left origin).

        Returns the frame's :class:`FrameStats`; timing includes ``glFinish``.
        """
        if self._released:
            raise TagcastError("this renderer was released")
        if self.volume is None:
            raise TagcastError("no volume: call set_volume before render")
        tagged = settings.mode != "baseline"
        if tagged and self.labels is None:
            raise TagcastError(f"render mode {settings.mode!r} needs labels; load labels "
                               "(or use mode 'baseline')")
        vx, vy, vw, vh = (int(v) for v in viewport)
        if vw < 1 or vh < 1:
            raise TagcastError(f"viewport must be at least 1×1 pixels, got {vw}×{vh}")
        iw = max(1, int(round(vw * settings.resolution_scale)))
        ih = max(1, int(round(vh * settings.resolution_scale)))

        cpu0, wall0 = time.process_time(), time.perf_counter()
        skip = self._sync_tables(lut, settings, tagged)
        needs_normals = settings.shading or self._mode_defines.get("HAS_CONTOUR", False)
        normals_wall = normals_cpu = None
        if tagged and needs_normals and settings.normals_from == "membership":
            if self._normals_dirty is not False and self.labels is not None:
                n_cpu0, n_wall0 = time.process_time(), time.perf_counter()
                self._sync_normals()       # timed apart: a label edit's cost, not the draw's
                normals_cpu = (time.process_time() - n_cpu0) * 1e3
                normals_wall = (time.perf_counter() - n_wall0) * 1e3
        elif "normals" not in self.textures.tex:
            self.textures.set_normals(np.zeros((1, 1, 1, 2), np.uint8))   # RG8: no normal
        defines = (
            (f"MODE_{settings.mode.upper()}", True),
            ("SHADING", settings.shading),
            ("SKIP", skip),
            ("CONTEXT", settings.context and tagged),
            ("COST_VIEW", settings.cost_view),
            ("NORMALS_INTENSITY", settings.normals_from == "intensity"),
            ("NORMALS_COMPUTED", settings.normals_from == "membership_computed"),
            ("SKIP_CELL", self._skip_unit(tagged)),
        ) + tuple(sorted(self._mode_defines.items()))
        if self.virtual is not None:
            defines += self.virtual.defines()
            if self.virtual_geometry is not None:   # the last of a repeated name wins
                defines += self.virtual.skip_defines(skip and tagged and not settings.context)
        prog, vao = self._program(defines)
        self._set_uniforms(prog, camera, settings, iw, ih)

        target_fbo, colour, info, _ = self._offscreen(iw, ih)
        ctx = self.ctx
        ctx.disable(ctx.BLEND | ctx.DEPTH_TEST | ctx.CULL_FACE)
        target_fbo.use()
        ctx.viewport = (0, 0, iw, ih)
        self.textures.use(UNITS)
        if self.virtual is not None:
            self.virtual.use(UNITS)
        vao.render(ctx.TRIANGLES, vertices=3)

        up_prog, up_vao = self._upscale_pass()
        fbo.use()
        ctx.viewport = (vx, vy, vw, vh)
        colour.use(location=0)
        up_vao.render(ctx.TRIANGLES, vertices=3)
        samples = inside = skipped_fraction = None
        if self.measure_samples:
            counts = np.frombuffer(info.read(), np.uint32).reshape(-1, 4).astype(np.int64)
            samples, inside, skipped = (int(v) for v in counts[:, 1:].sum(0))
            skipped_fraction = skipped / (samples + skipped) if samples + skipped else 0.0
        ctx.finish()
        cpu_ms = (time.process_time() - cpu0) * 1e3 - (normals_cpu or 0.0)
        wall_ms = (time.perf_counter() - wall0) * 1e3 - (normals_wall or 0.0)
        self._last_view = ((vx, vy, vw, vh), (iw, ih))
        return FrameStats(wall_ms, cpu_ms, samples, skipped_fraction, (iw, ih), inside,
                          normals_wall, normals_cpu)

    def _set_uniforms(self, prog, camera: OrbitCamera, settings: RenderSettings, iw: int, ih: int):
        vol = self.volume
        shape = np.array(vol.data.shape)
        affine = np.asarray(vol.affine, float)
        if self.virtual is not None and self.virtual_geometry is not None:
            shape, affine = np.array(self.virtual_geometry[0]), np.asarray(self.virtual_geometry[1], float)
        view = camera.view_matrix()
        proj = camera.projection_matrix(iw / ih)
        w2v = np.linalg.inv(affine)
        voxel_mm = np.linalg.norm(affine[:3, :3], axis=0)
        step_mm = settings.step * float(voxel_mm.min())
        if self.virtual is not None and self.virtual_geometry is not None:
            # march at the finest level the brick cache draws this frame (level-L voxels are 2^L
            # level-0 voxels): no more samples than that data has; 1 once level 0 is drawn
            step_mm *= 2.0 ** getattr(self.virtual, "step_level", 0)
        light = np.asarray(settings.light_dir, float)
        lo_box = np.asarray(settings.clip_min) * shape - 0.5
        hi_box = np.asarray(settings.clip_max) * shape - 0.5
        unit = self._skip_unit(settings.mode != "baseline")
        values = {
            "u_shape": tuple(int(v) for v in shape),
            "u_skip_grid": tuple(-(-int(n) // unit) for n in shape),
            "u_viewport": (0.0, 0.0, float(iw), float(ih)),
            "u_step_mm": step_mm,
            "u_step_rel": float(settings.step),
            "u_box_lo": tuple(float(v) for v in lo_box),
            "u_box_hi": tuple(float(v) for v in hi_box),
            "u_ert": float(settings.ert_threshold),
            "u_background": tuple(float(v) for v in settings.background),
            "u_context_opacity": float(settings.context_opacity),
            "u_cost_scale": float(np.linalg.norm(shape) / settings.step),
            "u_light_eye": tuple(float(v) for v in light / np.linalg.norm(light)),
            "u_phong": (settings.ambient, settings.diffuse, settings.specular, settings.shininess),
        }
        if self.virtual is not None and self.virtual_geometry is not None:
            values["u_skip_grid"] = self.virtual.skip_grid
        for name, v in values.items():
            if name in prog:
                prog[name].value = v
        mats = {
            "u_inv_view_proj": np.linalg.inv(proj @ view),
            "u_world_to_vox": w2v,
            "u_world_to_eye": view[:3, :3],
            "u_normal_to_eye": view[:3, :3] @ w2v[:3, :3].T,
        }
        for name, m in mats.items():
            if name in prog:
                prog[name].write(_mat(m))

    # ---- picking -----------------------------------------------------------------------------
    def pick(self, x: int, y: int) -> int | None:
        """FILE label value under pixel (x, y) of the last render's viewport (top-left origin):
        the object that contributes most opacity to that pixel, i.e. the one the user sees
        (a faint skin in front of a kidney gives the kidney).

        ``None`` when nothing visible is there (background, context, outside the viewport, or no
        render yet).
        """
        if self._last_view is None or self._target is None or self.labels is None:
            return None
        (vx, vy, vw, vh), (iw, ih) = self._last_view
        if not (0 <= x < vw and 0 <= y < vh):
            return None
        ix = min(int(x * iw / vw), iw - 1)
        iy = min(int((vh - 1 - y) * ih / vh), ih - 1)
        raw = self._target[0].read(viewport=(ix, iy, 1, 1), components=4, attachment=1, dtype="u4",
                                   alignment=1)
        cid = int(np.frombuffer(raw, np.uint32)[0])
        if cid == 0 or cid >= self.labels.n_ids:
            return None
        return int(self.labels.values[cid])

    def release(self) -> None:
        """Release every GL object this renderer owns (textures, programs, targets)."""
        if self._released:
            return
        self.textures.release()
        self._release_target()
        for vao in self._vaos.values():
            vao.release()
        for prog in self._programs.values():
            prog.release()
        if self._upscale is not None:
            for obj in self._upscale[::-1]:
                obj.release()
        self._programs.clear()
        self._vaos.clear()
        self._upscale = None
        self._released = True



#: bytes of the largest texture a frame may need.  Mesa llvmpipe refuses textures above 1 GiB
#: (measured: a 8192² frame works, 11585² gives "framebuffer is not complete" after seconds);
#: the pick-info attachment is the largest, 16 bytes per pixel.
MAX_TARGET_BYTES = 2**30
_TARGET_BYTES_PER_PIXEL = 16 + 4 + 4  # pick info (RGBA u32) + colour + the caller's RGBA8 frame


def check_frame_size(ctx, width: int, height: int) -> None:
    """Refuse, before any work, a frame size this context cannot render.

    Checks the context's texture, viewport and framebuffer limits, the largest texture the
    renderer allocates (:data:`MAX_TARGET_BYTES`) and half of the machine's memory (on
    llvmpipe, GL memory is process memory).  Raises TagcastError naming the largest size that
    fits."""
    info = ctx.info
    most = min(int(info.get("GL_MAX_TEXTURE_SIZE", 16384)), int(info.get("GL_MAX_RENDERBUFFER_SIZE", 16384)),
               *(int(v) for v in tuple(info.get("GL_MAX_VIEWPORT_DIMS", (16384, 16384)))[:2]),
               int(info.get("GL_MAX_FRAMEBUFFER_WIDTH", 16384)), int(info.get("GL_MAX_FRAMEBUFFER_HEIGHT", 16384)))
    if width > most or height > most:
        raise TagcastError(f"frame size {width}x{height}: this GL context draws at most {most} pixels "
                           "per side; choose a smaller size")
    pixels = int(width) * int(height)
    if pixels * 16 > MAX_TARGET_BYTES:
        side = int(math.sqrt(MAX_TARGET_BYTES // 16))
        raise TagcastError(f"frame size {width}x{height}: {pixels / 1e6:.0f} million pixels need a "
                           f"{pixels * 16 / 2**30:.1f} GiB render target, more than the "
                           f"{MAX_TARGET_BYTES / 2**30:.0f} GiB a GL texture may take; at most "
                           f"{side * side / 1e6:.0f} million pixels (e.g. {side}x{side})")
    try:
        memory = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        memory = None
    if memory is not None and pixels * _TARGET_BYTES_PER_PIXEL > memory // 2:
        raise TagcastError(f"frame size {width}x{height} needs "
                           f"{pixels * _TARGET_BYTES_PER_PIXEL / 2**30:.1f} GiB of GL memory; this "
                           f"machine has {memory / 2**30:.1f} GiB; choose a smaller size")


class OffscreenRenderer:
    """A :class:`VolumeRenderer` with its own RGBA8 framebuffer: many frames of one scene.

    The headless path behind :func:`render_image`, ``tagcast render --bench`` and the figure
    scripts; the volume is uploaded once.  ``frame()`` returns (H, W, 4) uint8, row 0 on top.
    Use as a context manager (or call :meth:`release`) to free the GL objects.
    """

    def __init__(self, volume: Volume, labels: LabelVolume | None, size=(512, 512), *, ctx=None):
        from tagcast.renderer.context import headless_context

        w, h = (int(v) for v in size)
        if w < 1 or h < 1 or w > 16384 or h > 16384:
            raise TagcastError(f"image size must be between 1×1 and 16384×16384, got {w}×{h}")
        self.ctx = ctx or headless_context()
        self.size = (w, h)
        self.renderer = VolumeRenderer(self.ctx)
        self._colour = self.ctx.renderbuffer(self.size, 4, dtype="f1")
        self.fbo = self.ctx.framebuffer(color_attachments=[self._colour])
        self.last_stats: FrameStats | None = None
        try:
            self.renderer.set_volume(volume, labels)
        except BaseException:
            self.release()
            raise

    def frame(self, camera: OrbitCamera, lut: LookupTable, settings: RenderSettings) -> np.ndarray:
        """Draw one frame; its :class:`FrameStats` is kept in ``last_stats``."""
        w, h = self.size
        self.fbo.use()
        self.fbo.clear(*settings.background)
        self.last_stats = self.renderer.render(self.fbo, (0, 0, w, h), camera, lut, settings)
        return self.read()

    def read(self) -> np.ndarray:
        """The framebuffer as (H, W, 4) uint8 RGBA, row 0 the top of the picture."""
        w, h = self.size
        img = np.frombuffer(self.fbo.read(components=4, alignment=1), np.uint8).reshape(h, w, 4)
        return img[::-1].copy()

    def release(self) -> None:
        from tagcast.renderer.context import release_framebuffer

        release_framebuffer(self.fbo)   # a live framebuffer stays bound (see there)
        self._colour.release()
        self.renderer.release()

    def __enter__(self) -> "OffscreenRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def render_image(volume: Volume, labels: LabelVolume | None, lut: LookupTable, camera: OrbitCamera,
                 settings: RenderSettings, size=(512, 512), *, ctx=None) -> np.ndarray:
    """Render one frame headlessly; returns (H, W, 4) uint8 RGBA with row 0 the TOP of the picture.

    ``size`` is (width, height).  Without ``ctx`` the process-wide headless EGL context is used.
    A fresh renderer is made for each call (uploads included); keep an :class:`OffscreenRenderer`
    for repeated frames.
    """
    with OffscreenRenderer(volume, labels, size, ctx=ctx) as off:
        return off.frame(camera, lut, settings)
