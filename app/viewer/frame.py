"""One frame of the viewer UI, shared by the glfw window and the headless EGL UI.

Between ``imgui.new_frame()`` and ``imgui.render()`` the owner (:mod:`tagcast.viewer.window` or
:mod:`tagcast.viewer.headless_ui`) calls :meth:`ViewerFrame.draw`.  It

1. lays the screen out (:func:`layout`): the 3D view, the three slice views under it, the panel
   on the right;
2. draws the panel (:mod:`tagcast.viewer.panel`) first, so an edit shows in the same frame;
3. turns mouse and keys over the 3D view into :mod:`tagcast.viewer.actions` (orbit, pan, zoom, pick,
   shortcuts); a drag, a wheel burst or a held panel slider that changes the picture switch the
   state to drag quality (``ViewerState.interacting``), and it refines when they end;
4. refreshes the slice textures when their inputs changed and draws the slice views (their
   zoom, pan, maximised view, window/level drag and measuring tools: :mod:`tagcast.viewer.slice_tools`);
5. raymarches the 3D view into an offscreen texture — only when something it depends on changed
   (camera, LUT revision, settings, labels, size), so an idle frame costs almost nothing on
   llvmpipe — and draws it as the ImGui background, with the slice crosshair projected on it.
   Once the picture has not changed for :attr:`ViewerFrame.settle_s` (the interactive window
   sets it; off by default and in scripted runs) a picture shaded from the stored 2-byte
   membership normals is drawn once more with normals computed in the shader
   (``normals_from="membership_computed"``, exact); any change goes back to the fast frames;
6. works out the line under the mouse (voxel, value, object: :mod:`tagcast.viewer.hover`) from
   the views as last laid out and draws it at the top left of the 3D view — no upload, no
   raymarch for it.

GL objects come from the moderngl context the owner gives; nothing here creates a window.
ImGui coordinates are window units; the offscreen 3D texture is in framebuffer pixels
(``fb_scale`` × the rect), which is what keeps HiDPI screens sharp.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, fields

import numpy as np
from tagcast.model import slices
from tagcast.model.state import ViewerState
from tagcast.viewer.actions import camera as camera_actions
from tagcast.viewer.actions import keys as keys_actions
from tagcast.viewer.actions import slices as slices_actions
from tagcast.viewer.editor import history, scissors, seeds3d, threshold, tools
from tagcast.viewer.editor.mouse import EditMouse
from tagcast.viewer.hover import HoverReadout
from tagcast.viewer.refining import Refiner
from tagcast.viewer.fine_slices import SlicePlanes
from tagcast.viewer.glyphs import on_screen
from tagcast.viewer.slice_tools import SliceViews

PANEL_WIDTH = 460.0
SETTLE_S = 0.3              # the interactive window's delay before the exact settled frame
COMPUTED_COST = 5.0         # a computed-normals frame costs up to ~5x a stored one on llvmpipe
SETTLE_MAX_MS = 1500.0      # no settled frame whose estimated cost would block input longer


@dataclass(frozen=True)
class Rect:
    """x, y (top-left), w, h in window units."""

    x: float
    y: float
    w: float
    h: float

    def contains(self, px: float, py: float) -> bool:
        return self.x <= px < self.x + self.w and self.y <= py < self.y + self.h


def layout(width: float, height: float, *, panel_visible: bool = True, show_slices: bool = True,
           panel_width: float = PANEL_WIDTH) -> dict[str, Rect]:
    """Screen regions: ``view3d``, ``slices`` (strip under the 3D view) and ``panel``.

    Sizes never go negative (a 0×0 minimised window gives empty rects)."""
    width, height = max(0.0, float(width)), max(0.0, float(height))
    pw = min(panel_width, width * 0.6) if panel_visible else 0.0
    main_w = width - pw
    strip = round(height / 3) if show_slices else 0.0
    return {
        "view3d": Rect(0.0, 0.0, main_w, height - strip),
        "slices": Rect(0.0, height - strip, main_w, strip),
        "panel": Rect(main_w, 0.0, pw, height),
    }


def _settings_key(s) -> tuple:
    # transfer_function is a list of points, or None (the default ramp): hashable either way
    return tuple((f.name, tuple(map(tuple, v)) if f.name == "transfer_function" and v is not None else v)
                 for f in fields(s) for v in [getattr(s, f.name)])


class ViewerFrame:
    """GL resources of the viewer (renderer, 3D texture, slice textures) and the per-frame UI."""

    def __init__(self, ctx, state: ViewerState, *, panel=None):
        self.ctx = ctx
        self.state = state
        self.renderer = None
        self.renderer_error: str | None = None
        self._fbo = None
        self._tex3d = None
        self._key3d = None
        self._uploaded = (None, None)  # (volume_revision, labels_revision) on the GPU
        self.refiner = Refiner()         # coarse-first refinement of a big scene (viewer.refining)
        self.seed_overlay = seeds3d.SeedOverlay()   # the Edit tab's seed points in the 3D view
        self.refinement_text = ""        # its level indicator as last drawn
        self._slice_tex: dict[str, object] = {}
        self._slice_key: dict[str, tuple] = {}
        self.last_render_stats = None
        self.renders = 0                 # number of 3D raymarches (idle frames do none)
        self.settle_s: float | None = None   # exact-normals frame after this many idle seconds
        self.settle_max_ms: float | None = SETTLE_MAX_MS
        # the clock of the settle delay and of the wheel burst's end (tests inject their own)
        self.clock = time.monotonic
        self.settled = False             # the 3D texture holds the settled exact-normals frame
        self._changed_at = 0.0           # clock() when the 3D picture last changed
        self.view3d_rect = Rect(0, 0, 0, 0)
        self.slice_rects: dict[str, Rect] = {}
        self.slice_fits: dict[str, Rect] = {}     # each slice picture's visible part (its cell)
        self.hover = HoverReadout()      # the voxel, value and object under the mouse
        self.hover_shown = ""            # its line as drawn over the 3D view
        self.slice_headers: dict[str, str] = {}   # "axial 42/192" as drawn over each slice view
        self.fb_scale = (1.0, 1.0)
        self.crosshair_3d = None         # screen position of the crosshair in the 3D view
        self.ui_scale = 1.0              # HiDPI content scale of fonts/widgets (see app.window)
        self._press = None               # (button, x, y, dragged)
        self.key_presses = []            # keys pressed since the last frame (host's InputQueue)
        self._slice_wheel = 0.0          # wheel notches over a slice view not yet turned into steps
        self._wheel_until = None         # wheel zoom counts as interaction until this time
        self.idle_refine_s = 0.3
        self._editing = False            # a held panel widget is changing the picture
        self.edit_mouse = EditMouse()    # left button with an Edit tool: paint, not orbit
        self.slice_views = SliceViews()  # slice zoom/pan/maximise, W/L drag, measuring tools
        self.slice_planes = SlicePlanes()  # finer levels' planes of a brick-cache scene
        self.slice_buttons: dict[str, Rect] = {}   # each slice view's maximise/restore button
        if panel is None:
            from tagcast.viewer.panel import Panel

            panel = Panel()
        self.panel = panel

    # ---- GL resources ------------------------------------------------------------------------
    def _ensure_renderer(self):
        if self.renderer is None and self.renderer_error is None:
            try:
                from tagcast.renderer.renderer import VolumeRenderer

                self.renderer = VolumeRenderer(self.ctx)
            except NotImplementedError:
                self.renderer_error = "the 3D renderer is not part of this build yet"
            except Exception as err:  # noqa: BLE001 - shown in the 3D view, the UI keeps running
                self.renderer_error = f"3D renderer failed: {type(err).__name__}: {err}"
        return self.renderer

    def _sync_scene(self) -> None:
        """Upload the volume / labels when their revisions changed (the LUT the renderer diffs)."""
        st = self.state
        r = self._ensure_renderer()
        if r is None or st.volume is None:
            return
        self._uploaded = self.refiner.stop_if_scene_changed(st, self._uploaded)
        vol_rev, lab_rev = self._uploaded
        if vol_rev != st.volume_revision:
            r.set_volume(st.volume, st.labels)
        elif lab_rev != st.labels_revision and st.labels is not None:
            # an editor stroke uploads only the boxes it changed (the renderer's region upload)
            boxes = history.regions_since(st, lab_rev) if r.labels is st.labels else None
            for box in boxes if boxes is not None else [None]:
                r.set_labels(st.labels, box)
        elif lab_rev != st.labels_revision:
            r.set_volume(st.volume, None)
        self._uploaded = (st.volume_revision, st.labels_revision)

    def render_3d(self, size_px: tuple[int, int], *, force: bool = False):
        """Raymarch into the offscreen texture if anything changed; returns FrameStats or None."""
        st = self.state
        w, h = int(size_px[0]), int(size_px[1])
        if w < 1 or h < 1 or st.volume is None:
            return None
        if self._ensure_renderer() is None:
            return None
        # new blocks on the GPU change the picture too
        refined, self._uploaded = self.refiner.step(st, self.renderer, self._uploaded,
                                                    self.last_render_stats)
        st.keep_scan_as_context()       # the first object's voxels: the scan stays as context
        settings = st.effective_settings()
        key = (st.camera.key(), id(st.lut), st.lut.revision, _settings_key(settings),
               st.labels_revision, st.volume_revision, w, h, refined)
        now = self.clock()
        if not force and key == self._key3d:
            if not self._settle_due(now, settings):
                return None
            settings = settings.replace(normals_from="membership_computed")
            self.settled = True      # set before drawing: a failed exact frame is not retried
        else:
            self._changed_at, self.settled = now, False
        if self._tex3d is None or self._tex3d.size != (w, h):
            from tagcast.renderer.context import release_framebuffer

            if self._fbo is not None:
                release_framebuffer(self._fbo)   # leaves a live framebuffer bound for moderngl
            if self._tex3d is not None:
                self._tex3d.release()
            self._tex3d = self.ctx.texture((w, h), 4)
            self._fbo = self.ctx.framebuffer(color_attachments=[self._tex3d])
        from tagcast.errors import TagcastError

        self._key3d = key
        try:
            self._sync_scene()
            self.last_render_stats = self.renderer.render(self._fbo, (0, 0, w, h), st.camera, st.lut,
                                                          settings)
        except TagcastError as err:  # e.g. a volume too big for this GPU: say so, keep running
            st.error = str(err)
            return None
        self.renders += 1
        return self.last_render_stats

    def _settle_due(self, now: float, settings) -> bool:
        """The unchanged picture is due its one exact-normals frame: settling is on, the picture
        has rested ``settle_s`` (no drag, no refinement bringing blocks in), it was shaded from
        the stored membership normals, and the exact frame's estimated cost is not too long."""
        if self.settle_s is None or self.settled or self.state.interacting or self.refiner.active:
            return False
        if now - self._changed_at < self.settle_s or not self.renderer.reads_stored_normals(settings):
            return False
        last = self.last_render_stats
        return (self.settle_max_ms is None or last is None
                or last.wall_ms * COMPUTED_COST <= self.settle_max_ms)

    def save_3d_view(self, path, size: tuple[int, int]) -> str:
        """Render the 3D view alone (this view, LUT and settings, no panel) at ``size`` = (w, h)
        pixels, framed to that size and with the crosshair and the 3D ruler as on screen
        (:mod:`tagcast.viewer.view_shot`), and write it as PNG (atomically; the caller checked
        overwrite).  Returns the path."""
        from tagcast.viewer import view_shot

        from tagcast.atomic import atomic_write_png, check_writable
        from tagcast.renderer.renderer import check_frame_size

        st = self.state
        w, h = int(size[0]), int(size[1])
        if st.volume is None or self._ensure_renderer() is None:
            from tagcast.errors import TagcastError

            raise TagcastError("nothing to save: open a volume first")
        check_frame_size(self.ctx, w, h)
        check_writable(path, force=True)
        self._sync_scene()
        tex = self.ctx.texture((w, h), 4)
        fbo = self.ctx.framebuffer(color_attachments=[tex])
        v = self.view3d_rect
        cam = view_shot.framed_camera(st.camera, st.volume, (w, h), (v.w, v.h))
        try:
            self.renderer.render(fbo, (0, 0, w, h), cam, st.lut, st.settings)
            rgba = np.frombuffer(tex.read(), np.uint8).reshape(h, w, 4)[::-1]
        finally:
            from tagcast.renderer.context import release_framebuffer

            release_framebuffer(fbo)
            tex.release()
            self._key3d = None   # the renderer's last view is the screenshot's: draw the view again
        cross = None
        if st.show_crosshair:
            cross = (slices_actions.cursor_world(st), 0.08 * st.camera.radius,
                     {0: slices.VIEW_COLOURS["sagittal"], 1: slices.VIEW_COLOURS["coronal"],
                      2: slices.VIEW_COLOURS["axial"]})
        tools = self.slice_views
        rgb = view_shot.draw_marks(rgba[..., :3], cam, crosshair=cross, ruler=tools.ruler_3d,
                                   ruler_mm=tools.ruler_3d_mm,
                                   line_px=max(2, round(2 * h / max(v.h, 1.0))))
        atomic_write_png(path, rgb, force=True)
        return str(path)

    def view3d_pixels(self) -> np.ndarray | None:
        """The last 3D frame as (H, W, 4) uint8, row 0 at the top."""
        if self._fbo is None:
            return None
        w, h = self._tex3d.size
        return np.frombuffer(self._tex3d.read(), np.uint8).reshape(h, w, 4)[::-1]

    def slice_texture(self, view: str, thickness=(1, 1)):
        """The moderngl texture of a slice view, refreshed when its inputs changed;
        ``thickness``: the crosshair's texels (wider when the picture is drawn smaller than its
        texels, so that its line is not skipped)."""
        st = self.state
        if st.volume is None:
            return None
        thickness = tuple(int(t) for t in thickness)
        key = (tuple(st.cursor), st.window, st.level, st.overlay_alpha, st.overlay_outline,
               st.show_overlay, st.show_crosshair, id(st.lut), st.lut.revision, st.labels_revision,
               st.volume_revision, tools.overlay_key(st), thickness)
        tex = self._slice_tex.get(view)
        if tex is not None and self._slice_key.get(view) == key:
            return tex
        img = tools.decorate_slice(st, view, np.ascontiguousarray(
            slices_actions.slice_image(st, view, thickness)))
        from tagcast.renderer.textures import write_rgba_picture

        tex = self._slice_tex[view] = write_rgba_picture(self.ctx, tex, img)
        self._slice_key[view] = key
        return tex

    @property
    def refining(self) -> bool:
        """True while a coarse-first refinement still has blocks to bring in."""
        return self.refiner.active

    @property
    def slices_pending(self) -> bool:
        """True while a slice view waits for a finer level's plane, or the line under the mouse,
        the crosshair readout or a click's object for their voxel's file chunks (the window
        keeps drawing)."""
        from tagcast.viewer.fine_levels import fine_levels

        fine = fine_levels(self.state) if self.state.volume is not None else None
        slices_tab = self.panel.tabs.get("Slices")
        return (self.slice_planes.pending > 0 or self.hover.pending
                or (fine is not None and fine.pending_pick is not None)
                or bool(getattr(slices_tab, "readout_pending", False)))

    @property
    def refinement(self):
        """The refinement the frame runs (``refiner.refinement``; None when none)."""
        return self.refiner.refinement

    def release(self) -> None:
        self.refiner.cancel()
        self.slice_planes.release()
        if self._fbo is not None:
            from tagcast.renderer.context import release_framebuffer

            release_framebuffer(self._fbo)
        for obj in [self._tex3d, *self._slice_tex.values()]:
            if obj is not None:
                obj.release()
        self._slice_tex.clear()
        self.seed_overlay.release()
        if self.renderer is not None:
            self.renderer.release()
            self.renderer = None

    # ---- the frame ---------------------------------------------------------------------------
    def draw(self, display_size: tuple[float, float], fb_scale: tuple[float, float] = (1.0, 1.0)) -> None:
        """Build this frame's UI (call between imgui.new_frame() and imgui.render())."""
        from imgui_bundle import imgui

        st = self.state
        self.fb_scale = fb_scale
        rects = layout(*display_size, panel_visible=st.panel_visible, show_slices=st.show_slices,
                       panel_width=PANEL_WIDTH * self.ui_scale)
        if self.slice_views.maximised and st.show_slices:
            # a maximised slice view takes the 3D view's place too
            v3, strip = rects["view3d"], rects["slices"]
            rects["slices"] = Rect(v3.x, v3.y, v3.w, v3.h + strip.h)
            rects["view3d"] = Rect(v3.x, v3.y, 0.0, 0.0)
        self.view3d_rect = rects["view3d"]
        # before the panel draws it: this frame's mouse over the views as last laid out
        self.hover.update(self, imgui)
        picked = slices_actions.finish_pick(st)    # a click whose level-0 chunks have arrived
        if picked is not None:
            self.panel.scroll_to = picked
        self._handle_keys(imgui)
        self._escape_closes_popups(imgui)
        self.panel.rects = {}
        # the panel first, so that an edit made in this frame is already in this frame's pictures
        before = (id(st.lut), st.lut.revision, _settings_key(st.settings))
        self.panel.poll(st)
        if st.panel_visible:
            self.panel.draw(st, self, rects["panel"])
        self.panel.draw_popups(st)
        self._edit_quality(imgui, before)
        self._handle_3d_mouse(imgui, rects["view3d"])
        if st.show_slices:
            self._draw_slices(imgui, rects["slices"])
        v = rects["view3d"]

        self.render_3d((round(v.w * fb_scale[0]), round(v.h * fb_scale[1])),
                       force=self.seed_overlay.changed(st))
        # the grow seeds over the 3D view, while they are shown
        self.seed_overlay.draw(self.ctx, self._fbo, st,
                               None if self._tex3d is None else self._tex3d.size)
        dl = imgui.get_background_draw_list()
        if self._tex3d is not None and v.w >= 1 and v.h >= 1 and st.volume is not None:
            dl.add_image(imgui.ImTextureRef(self._tex3d.glo), imgui.ImVec2(v.x, v.y),
                         imgui.ImVec2(v.x + v.w, v.y + v.h), imgui.ImVec2(0, 1), imgui.ImVec2(1, 0))
        if st.show_crosshair and st.volume is not None and v.w >= 1 and v.h >= 1:
            self._draw_3d_crosshair(imgui, dl, v)
        if self.slice_views.ruler_3d and st.volume is not None and v.w >= 1 and v.h >= 1:
            self.slice_views.draw_3d_marks(imgui, dl, st, v)
        self._draw_hover(imgui, dl, v, rects["slices"])
        if self.renderer_error and v.w > 0:
            dl.add_text(imgui.ImVec2(v.x + 10, v.y + 10), 0xFF60A0FF, on_screen(self.renderer_error))
        self.refinement_text = self.refiner.indicator(st)   # the level indicator of a big volume
        if self.refinement_text and v.w > 0 and v.h > 0:
            dl.add_text(imgui.ImVec2(v.x + 10, v.y + v.h - 24), 0xFFFFFFFF, self.refinement_text)
        if st.volume is None and v.w > 0:
            dl.add_text(imgui.ImVec2(v.x + 10, v.y + 30), 0xFFFFFFFF,
                        "Open a volume: File tab, drag and drop a file, or 'tagcast view FILE'")

    def _draw_hover(self, imgui, dl, v: Rect, strip: Rect) -> None:
        """The line under the mouse (:mod:`tagcast.viewer.hover`) at the top left of the 3D view
        (at the foot of the slice strip while a slice view is maximised over it), dark-rimmed
        white text readable over any picture; ``hover_shown`` is what was drawn."""
        text = self.hover.text
        self.hover_shown = ""
        if not text:
            return
        if v.w >= 1 and v.h >= 1:
            x, y = v.x + 10, v.y + (30 if self.renderer_error else 10)
        elif strip.w >= 1 and strip.h >= 1:
            dl = imgui.get_foreground_draw_list()
            x, y = strip.x + 6, strip.y + strip.h - 20
        else:
            return
        drawn = on_screen(text)          # the font has no '…' ("reading…" showed "reading?")
        for dx, dy in ((-1, 0), (1, 0), (0, -1), (0, 1)):
            dl.add_text(imgui.ImVec2(x + dx, y + dy), 0xFF000000, drawn)
        dl.add_text(imgui.ImVec2(x, y), 0xFFFFFFFF, drawn)
        self.hover_shown = text          # the line itself (its typography; drawn as on_screen spells it)

    def _draw_3d_crosshair(self, imgui, dl, v: Rect) -> None:
        """The slice crosshair in the 3D view: three short lines through the cursor voxel along
        the R, A and S axes, in the colours of the planes they cross (linked with the slices)."""
        st = self.state
        centre = slices_actions.cursor_world(st)
        p0 = slices_actions.project(st, centre, v.w, v.h)
        if p0 is None:
            return
        length = 0.08 * st.camera.radius
        colours = {0: slices.VIEW_COLOURS["sagittal"], 1: slices.VIEW_COLOURS["coronal"],
                   2: slices.VIEW_COLOURS["axial"]}
        for axis, (r, g, b) in colours.items():
            d = np.zeros(3)
            d[axis] = length
            a = slices_actions.project(st, centre - d, v.w, v.h)
            c = slices_actions.project(st, centre + d, v.w, v.h)
            if a is None or c is None:
                continue
            col = 0xFF000000 | (b << 16) | (g << 8) | r
            dl.add_line(imgui.ImVec2(v.x + a[0], v.y + a[1]), imgui.ImVec2(v.x + c[0], v.y + c[1]),
                        col, 2.0)
        self.crosshair_3d = (v.x + p0[0], v.y + p0[1])

    # ---- input -------------------------------------------------------------------------------
    def _handle_keys(self, imgui) -> None:
        """The viewer's shortcuts: every key pressed since the last frame, in order, with the
        modifiers held at the press (the host's InputQueue), so quick keys never back up.  A
        text field keeps its keys unless the user works in the 3D view or the slices (the mouse
        there, no panel under it): then the field lets go and the keys are view keys."""
        io = imgui.get_io()
        presses, self.key_presses = self.key_presses, []
        if imgui.internal.get_top_most_popup_modal() is not None:
            # a modal (an error, Restore autosave, Unsaved edits) holds the keyboard, its fields
            # included (the close prompt's file name): keys typed while it is up turned the 3D
            # view ('i': inferior) and changed the tool ('e': erase)
            return
        if io.want_text_input:
            if not (presses or io.mouse_wheel or imgui.is_mouse_clicked(0)) \
                    or not self._pointer_over_views(imgui, io):
                return
            imgui.internal.clear_active_id()      # the text field loses the keyboard ...
            io.clear_input_keys()                 # ... and does not get this frame's characters
        names = {imgui.Key.z: "z", imgui.Key.y: "y", imgui.Key.home: "home", imgui.Key.f12: "f12",
                 imgui.Key.f2: "f2", imgui.Key.tab: "tab", imgui.Key.c: "c", imgui.Key.q: "q"}
        for ch in "0123456":
            names[getattr(imgui.Key, f"_{ch}")] = ch
        for ch in "aplrsih":
            names[getattr(imgui.Key, ch)] = ch
        names.update({imgui.Key.b: "b", imgui.Key.e: "e", imgui.Key.g: "g", imgui.Key.n: "n",
                      imgui.Key.left_bracket: "[", imgui.Key.right_bracket: "]"})  # the editor's
        for press in presses:
            if press.key == imgui.Key.f1:
                self.panel.windows.help_open = not self.panel.windows.help_open
            name = names.get(press.key)
            if name is None:
                continue
            if not keys_actions.key(self.state, name, ctrl=press.ctrl, shift=press.shift) \
                    and not press.ctrl:
                tools.key(self.state, name)

    def _pointer_over_views(self, imgui, io) -> bool:
        """The mouse is over the 3D view or a slice view, and no other window (the panel, the
        Screenshot or help window floating over the 3D view) is under it."""
        x, y = io.mouse_pos.x, io.mouse_pos.y
        hovered = imgui.get_current_context().hovered_window
        if hovered is None:          # the 3D view is drawn behind every window
            return self.view3d_rect.contains(x, y)
        return (hovered.root_window.name == "##slices"
                and any(r.contains(x, y) for r in self.slice_rects.values()))

    @staticmethod
    def _escape_closes_popups(imgui) -> None:
        """Escape closes an open colour picker, combo or menu (ImGui does so only with keyboard
        navigation on); the error popup handles its own Escape."""
        if (imgui.is_key_pressed(imgui.Key.escape, False)
                and imgui.is_popup_open("", imgui.PopupFlags_.any_popup_id)):
            imgui.internal.close_popups_except_modals()

    def _handle_3d_mouse(self, imgui, rect: Rect) -> None:
        io = imgui.get_io()
        st = self.state
        mx, my = io.mouse_pos.x, io.mouse_pos.y
        over = rect.contains(mx, my) and not io.want_capture_mouse
        if self.edit_mouse.view3d(imgui, st, rect, self._press is None):
            return  # an Edit tool paints with the left button
        if self._press is None:
            for button in (0, 1, 2):
                if over and imgui.is_mouse_clicked(button):
                    self._press = [button, mx, my, False]
                    break
            now = self.clock()      # the injected clock (tests step it), as the settle delay's
            if over and io.mouse_wheel:
                camera_actions.zoom(st, io.mouse_wheel)
                # a wheel burst renders at drag quality and refines once the wheel rests
                if not st.interacting:
                    camera_actions.begin_drag(st)
                self._wheel_until = now + self.idle_refine_s
            elif self._wheel_until is not None and now >= self._wheel_until:
                self._wheel_until = None
                camera_actions.end_drag(st)
            return
        button, x0, y0, dragged = self._press
        self._wheel_until = None
        if imgui.is_mouse_down(button):
            dx, dy = io.mouse_delta.x, io.mouse_delta.y
            if not dragged and abs(mx - x0) + abs(my - y0) > 3:
                dragged = self._press[3] = True
                camera_actions.begin_drag(st)
                dx, dy = mx - x0, my - y0
            if dragged and (dx or dy):
                if button == 0 and not io.key_shift:
                    camera_actions.orbit(st, dx, dy)
                else:
                    camera_actions.pan(st, dx, dy, rect.h)
            return
        # released
        self._press = None
        if dragged:
            camera_actions.end_drag(st)
        elif button == 0 and rect.contains(x0, y0):
            self.pick_3d(x0 - rect.x, y0 - rect.y, add=io.key_ctrl)

    def _edit_quality(self, imgui, before) -> None:
        """While a slider or colour picker is held and changes the picture, render at drag
        quality; refine when it is released (a held widget re-renders every frame)."""
        st = self.state
        changed = before != (id(st.lut), st.lut.revision, _settings_key(st.settings))
        held = imgui.is_any_item_active()
        if changed and held and not self._editing and not st.interacting:
            self._editing = True
            camera_actions.begin_drag(st)
        elif self._editing and not held:
            self._editing = False
            camera_actions.end_drag(st)

    def pick_3d(self, x: float, y: float, *, add: bool = False):
        """Pick at (x, y) window units inside the 3D view; selects the object's row."""
        if self.renderer is None or self._fbo is None:
            return None
        px = int(x * self.fb_scale[0])
        py = int(y * self.fb_scale[1])
        value = self.renderer.pick(px, py)
        if self.slice_views.click_3d(self.state, value, x, y, self.view3d_rect.w, self.view3d_rect.h):
            return value   # a ruler end, not a selection
        slices_actions.pick_3d(self.state, value, add=add)
        if value is not None:
            self.panel.scroll_to = int(value)
        return value

    # ---- slice views -------------------------------------------------------------------------
    def _draw_slices(self, imgui, strip: Rect) -> None:
        st = self.state
        self.slice_rects = {}
        if strip.w < 1 or strip.h < 1:
            return
        flags = (imgui.WindowFlags_.no_decoration | imgui.WindowFlags_.no_move
                 | imgui.WindowFlags_.no_saved_settings | imgui.WindowFlags_.no_scroll_with_mouse
                 | imgui.WindowFlags_.no_bring_to_front_on_focus)
        imgui.set_next_window_pos(imgui.ImVec2(strip.x, strip.y))
        imgui.set_next_window_size(imgui.ImVec2(strip.w, strip.h))
        imgui.push_style_var(imgui.StyleVar_.window_padding, imgui.ImVec2(2, 2))
        imgui.begin("##slices", None, flags)
        imgui.pop_style_var()
        if st.volume is None:
            imgui.text("no volume")
            imgui.end()
            return
        shape = st.volume.data.shape[:3]
        shown = (self.slice_views.maximised,) if self.slice_views.maximised else slices.VIEWS
        cell_w = strip.w / len(shown)
        fits, self.slice_buttons = {}, {}
        io = imgui.get_io()
        fine = self.slice_planes.begin_frame(st)   # a brick-cache scene: finer planes on demand
        # the Threshold preview and the Scissors outline are drawn into the coarse pictures (the
        # editor's grid): no finer picture over them then
        previews = fine is not None and bool(threshold.overlay_key(st) or scissors.overlay_key(st))
        for n, view in enumerate(shown):
            box = (cell_w - 6, strip.h - 26)
            w, h = slices.fit_size(shape, st.volume.spacing, view, box)
            x0 = strip.x + n * cell_w + (cell_w - w) / 2
            y0 = strip.y + 22 + (strip.h - 24 - h) / 2
            fits[view] = fit = Rect(x0, y0, w, h)
            # zoom and pan move the whole picture's (virtual) rectangle, clipped to the cell
            vx, vy, vw, vh = self.slice_views.image_rect(view, fit)
            tile = None
            if fine is not None and w >= 1 and h >= 1 and not previews:
                tile = self.slice_planes.tile(self.ctx, st, view, (vx, vy, vw, vh), (x0, y0, w, h),
                                              self.fb_scale)
            imgui.set_cursor_screen_pos(imgui.ImVec2(strip.x + n * cell_w + 4, strip.y + 3))
            self.slice_headers[view] = self._slice_header(view, fine)
            imgui.text(self.slice_headers[view])
            imgui.same_line()
            if imgui.small_button(("restore" if self.slice_views.maximised else "max") + f"##{view}"):
                self.slice_views.toggle_maximised(view)
            a, b = imgui.get_item_rect_min(), imgui.get_item_rect_max()
            self.slice_buttons[view] = Rect(a.x, a.y, b.x - a.x, b.y - a.y)
            tex = self.slice_texture(view, slices.crosshair_thickness(
                slices.shape_of(shape, view), (vw * self.fb_scale[0], vh * self.fb_scale[1])))
            if tex is None or w < 1 or h < 1:
                fits.pop(view)
                continue
            imgui.push_clip_rect(imgui.ImVec2(x0, y0), imgui.ImVec2(x0 + w, y0 + h), True)
            imgui.set_cursor_screen_pos(imgui.ImVec2(vx, vy))
            imgui.image(imgui.ImTextureRef(tex.glo), imgui.ImVec2(vw, vh))
            if tile is not None:     # the finer level's part of the plane, over the coarse picture
                tx, ty, tw, th = tile.rect
                imgui.get_window_draw_list().add_image(imgui.ImTextureRef(tile.texture.glo),
                                                       imgui.ImVec2(tx, ty), imgui.ImVec2(tx + tw, ty + th))
            self.slice_rects[view] = Rect(vx, vy, vw, vh)
            if imgui.is_item_hovered():
                taken = self.slice_views.hovered(imgui, st, view, (vx, vy, vw, vh), fit)
                if io.mouse_wheel and not io.key_ctrl:
                    # every notch counts (ImGui sums a frame's wheel events): 10 quick notches
                    # are 10 slices; a touchpad's fractions add up
                    self._slice_wheel += io.mouse_wheel
                    steps = int(self._slice_wheel)
                    self._slice_wheel -= steps
                    if steps:
                        slices_actions.scroll_slice(st, view, steps)
                if (imgui.is_mouse_clicked(0) and not taken
                        and not self.edit_mouse.slice_press(imgui, st, view, self.slice_rects[view])):
                    u = (io.mouse_pos.x - vx) / vw
                    v = (io.mouse_pos.y - vy) / vh
                    value = slices_actions.pick_slice(st, view, u, v, add=io.key_ctrl, defer=True)
                    if value is not None:
                        self.panel.scroll_to = value
            self.slice_views.draw_marks(imgui, imgui.get_window_draw_list(), st, view, (vx, vy, vw, vh))
            imgui.pop_clip_rect()
        self.slice_planes.end_frame()
        self.slice_fits = {view: fits[view] for view in self.slice_rects if view in fits}
        self.edit_mouse.slice_follow(imgui, st, self.slice_rects)
        self.slice_views.follow(imgui, st, {k: (r.x, r.y, r.w, r.h) for k, r in self.slice_rects.items()},
                                fits)
        imgui.end()


    def _slice_header(self, view: str, fine) -> str:
        """``axial 42/192``; in a brick-cache scene level-0 planes and the level drawn, e.g.
        ``axial 531/1063 · level 0``, or ``· level 0 pending`` while a coarser level is shown
        (short: the three headers share the strip's width)."""
        text = slices_actions.plane_header(self.state, view)
        if fine is None:
            return text
        tile = self.slice_planes.shown.get(view)
        if tile is None:
            return f"{text} · level {fine.view_level.get(view, fine.level)}"
        if tile.pending:
            return f"{text} · level {tile.wanted} pending"
        return f"{text} · level {tile.level}"


class FrameClock:
    """Per-frame wall and CPU (process, all threads: llvmpipe renders on CPU threads) times."""

    def __init__(self):
        self.wall_ms: list[float] = []
        self.cpu_ms: list[float] = []
        self.dragging: list[bool] = []
        self.rendered: list[bool] = []
        self._t = None

    def start(self) -> None:
        self._t = (time.perf_counter(), time.process_time())

    def stop(self, *, dragging: bool = False, rendered: bool = False) -> None:
        w0, c0 = self._t
        self.wall_ms.append((time.perf_counter() - w0) * 1000.0)
        self.cpu_ms.append((time.process_time() - c0) * 1000.0)
        self.dragging.append(bool(dragging))
        self.rendered.append(bool(rendered))

    def summary(self) -> dict:
        def med(xs):
            return float(np.median(xs)) if xs else None

        drag_cpu = [c for c, d in zip(self.cpu_ms, self.dragging) if d]
        return {"frames": len(self.wall_ms), "wall_ms": [round(x, 3) for x in self.wall_ms],
                "cpu_ms": [round(x, 3) for x in self.cpu_ms], "dragging": self.dragging,
                "rendered_3d": self.rendered,
                "median_wall_ms": med(self.wall_ms), "median_cpu_ms": med(self.cpu_ms),
                "median_drag_cpu_ms": med(drag_cpu)}
