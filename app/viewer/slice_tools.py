"""What the mouse does in the slice views besides picking: window/level by right-drag, zoom
(Ctrl+wheel) and pan (middle drag), a maximised view, and the measuring tools (ruler, box and
circle statistics; the ruler also takes two clicks on surfaces in the 3D view).

The frame (:mod:`tagcast.viewer.frame`) asks :class:`SliceViews` where each slice picture goes:
zoom and pan move a *virtual* rectangle holding the whole slice picture (clipped to the view's
cell), so every screen → voxel mapping — picking, the Edit tab's strokes, the tools here — stays
"fraction of that rectangle", as without zoom.  The measurements are pure functions of
:mod:`tagcast.model.measure`; this module only routes the mouse and draws the marks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from tagcast.model import measure, slices
from tagcast.viewer.actions import scene
from tagcast.viewer.actions import slices as slices_actions

MIN_ZOOM, MAX_ZOOM = 1.0, 16.0
WINDOW_PER_PX = 1 / 150     # right-drag: window × e^(dx/150) (150 px to the right: × 2.7)
LEVEL_PER_PX = 1 / 300      # right-drag: level + dy · window/300 (drag down: darker)
MARK_COLOUR = 0xFFFFE040    # ABGR: cyan (the crosshair lines are red, green and yellow)
#: a tool's press becomes a new measurement only once the mouse moved this far (screen units):
#: a stray click keeps the measurement shown
MIN_DRAG = 3.0


def display_units(volume) -> str:
    """The intensity unit to print: the file's, or HU for data that looks like CT (NIfTI files
    rarely say; :func:`tagcast.viewer.actions.scene.looks_like_ct`)."""
    units = str((volume.metadata or {}).get("units", "") or "")
    return units or ("HU" if scene.looks_like_ct(volume) else "")


def _level_note(st, m=None) -> str:
    """Where a region's statistics stand in a brick-cache scene (``''`` elsewhere): the coarse
    level's, said as an estimate, while they are measured again on level 0 on a thread
    (:mod:`tagcast.viewer.level0_region`) and how far; `` (level 0)`` once they are; why not
    when that failed (the ruler needs no note: its mm do not depend on the level)."""
    from tagcast.viewer.fine_levels import fine_levels

    fine = fine_levels(st)
    if fine is None:
        return ""
    job = None if m is None else m.level0
    if job is None:
        return f" (level {fine.level}: an estimate)"
    if job.result is not None:
        return " (level 0)"
    if job.error:
        return f" (level {fine.level}; level 0 could not be measured: {job.error})"
    return f" (level {fine.level}: an estimate; measuring level 0... {100 * job.fraction:.0f} %)"


@dataclass
class Measurement:
    """A ruler or a drawn region on one slice plane: image positions (row, col) as floats."""

    kind: str                  # "ruler", "box" or "circle"
    view: str
    index: int
    p0: tuple[float, float]
    p1: tuple[float, float]
    text: str = ""             # the result: "23.4 mm" or the region statistics line
    stats: measure.RegionStats | None = None
    mm: float | None = None
    #: a brick-cache scene's box or circle: its level-0 measurement (viewer.level0_region) and
    #: the level-0 plane it reads
    level0: object = None
    level0_plane: int | None = None


class SliceViews:
    """UI-side state of the slice views: zoom and pan per view, the maximised view, the tool,
    the last measurements.  Kept by the frame (not in the ViewerState: nothing here is data)."""

    def __init__(self):
        self.zoom = {v: 1.0 for v in slices.VIEWS}
        self.centre = {v: (0.5, 0.5) for v in slices.VIEWS}   # image fraction shown mid-cell
        self.maximised: str | None = None
        self.tool = "none"
        self.ruler: Measurement | None = None
        self.region: Measurement | None = None
        self.ruler_3d: list[np.ndarray] = []                   # surface points, RAS mm
        self.ruler_3d_mm: float | None = None
        self.object_stats: tuple[int, measure.RegionStats] | None = None
        self._drag = None      # (button, view, start mouse, start values)

    # ---- layout ------------------------------------------------------------------------------
    def image_rect(self, view: str, fit):
        """The virtual rectangle (x, y, w, h) of the whole slice picture for a view whose
        unzoomed picture fills ``fit`` (a Rect)."""
        z = self.zoom[view]
        w, h = fit.w * z, fit.h * z
        cu, cv = self.centre[view]
        return (fit.x + fit.w / 2 - cu * w, fit.y + fit.h / 2 - cv * h, w, h)

    def _clamp_centre(self, view: str) -> None:
        half = 0.5 / self.zoom[view]
        cu, cv = self.centre[view]
        self.centre[view] = (min(max(cu, half), 1 - half), min(max(cv, half), 1 - half))

    def zoom_at(self, view: str, factor: float, fit, mouse) -> None:
        """Zoom by ``factor`` keeping the picture point under ``mouse`` (screen x, y) in place."""
        x, y, w, h = self.image_rect(view, fit)
        fu, fv = (mouse[0] - x) / w, (mouse[1] - y) / h
        self.zoom[view] = min(max(self.zoom[view] * factor, MIN_ZOOM), MAX_ZOOM)
        z = self.zoom[view]
        nw, nh = fit.w * z, fit.h * z
        # the new rectangle's origin puts (fu, fv) under the mouse again
        nx, ny = mouse[0] - fu * nw, mouse[1] - fv * nh
        self.centre[view] = ((fit.x + fit.w / 2 - nx) / nw, (fit.y + fit.h / 2 - ny) / nh)
        self._clamp_centre(view)

    def pan_by(self, view: str, dx: float, dy: float, fit) -> None:
        """Move the picture with the mouse by (dx, dy) screen units."""
        z = self.zoom[view]
        cu, cv = self.centre[view]
        self.centre[view] = (cu - dx / (fit.w * z), cv - dy / (fit.h * z))
        self._clamp_centre(view)

    def reset(self, view: str) -> None:
        self.zoom[view] = 1.0
        self.centre[view] = (0.5, 0.5)

    def toggle_maximised(self, view: str) -> None:
        self.maximised = None if self.maximised == view else view

    # ---- mouse -------------------------------------------------------------------------------
    def hovered(self, imgui, st, view: str, rect, fit) -> bool:
        """The mouse is over ``view``'s picture (virtual ``rect``: x, y, w, h): start a
        right-drag (window/level), a middle-drag (pan), a tool's left-drag, or Ctrl+wheel zoom.
        True when it took a left press (then the frame does not pick)."""
        io = imgui.get_io()
        mouse = (io.mouse_pos.x, io.mouse_pos.y)
        if io.mouse_wheel and io.key_ctrl:
            self.zoom_at(view, 1.25 ** io.mouse_wheel, fit, mouse)
        if self._drag is not None:
            return False
        if imgui.is_mouse_clicked(1):
            self._drag = (1, view, mouse, (st.window, st.level))
        elif imgui.is_mouse_clicked(2):
            self._drag = (2, view, mouse, None)
        elif imgui.is_mouse_clicked(0) and self.tool != "none" and not io.key_shift:
            p = self._image_point(st, view, rect, mouse)
            index = int(st.cursor[slices.fixed_axis(view)])
            # pending until dragged (follow): a click alone does not replace the last one
            self._drag = (0, view, mouse, Measurement(self.tool, view, index, p, p))
            return True
        return False

    # ---- tool and measurements (the Slices tab's widgets) ------------------------------------
    def set_tool(self, st, tool: str) -> None:
        """Choose the measuring tool; switching the ruler off clears its status hint."""
        self.tool = tool
        if tool != "ruler" and st.status.startswith(("ruler:", "3D ruler:")):
            st.status = ""

    def delete(self, st, which: str) -> None:
        """Delete a measurement: ``"ruler"``, ``"region"`` or ``"3d"`` (the 3D ruler)."""
        if which == "ruler":
            self.ruler = None
        elif which == "region":
            if self.region is not None and self.region.level0 is not None:
                self.region.level0.cancel()
            self.region = None
        else:
            self.ruler_3d, self.ruler_3d_mm = [], None
            if st.status.startswith("3D ruler:"):
                st.status = ""

    def follow(self, imgui, st, rects: dict, fits: dict) -> None:
        """Every frame after the slice views: continue or end a drag begun in one of them."""
        if self._drag is None:
            return
        button, view, start, extra = self._drag
        io = imgui.get_io()
        mouse = (io.mouse_pos.x, io.mouse_pos.y)
        if view not in rects:
            self._drag = None
            return
        if button == 1:
            w0, l0 = extra
            dx, dy = mouse[0] - start[0], mouse[1] - start[1]
            slices_actions.set_window_level(st, w0 * math.exp(dx * WINDOW_PER_PX), l0 + dy * w0 * LEVEL_PER_PX)
        elif button == 2:
            d = io.mouse_delta
            if d.x or d.y:
                self.pan_by(view, d.x, d.y, fits[view])
        elif extra is self.ruler or extra is self.region \
                or math.hypot(mouse[0] - start[0], mouse[1] - start[1]) >= MIN_DRAG:
            extra.p1 = self._image_point(st, view, rects[view], mouse)
            self._measure(st, extra)
            if extra.kind == "ruler":
                self.ruler = extra
            else:
                if self.region is not None and self.region is not extra \
                        and self.region.level0 is not None:
                    self.region.level0.cancel()
                self.region = extra
        if not imgui.is_mouse_down(button):
            if button == 0 and extra is self.region:   # the drag ended: level 0 now, once
                self.measure_level0(st, extra)
            self._drag = None

    @staticmethod
    def _image_point(st, view, rect, mouse) -> tuple[float, float]:
        """(row, col) in the slice picture (pixel centres at integers) under a screen point."""
        x, y, w, h = rect
        rows, cols = slices.shape_of(st.volume.data.shape[:3], view)
        col = (mouse[0] - x) / w * cols - 0.5
        row = (mouse[1] - y) / h * rows - 0.5
        return (min(max(row, 0.0), rows - 1.0), min(max(col, 0.0), cols - 1.0))

    def _measure(self, st, m: Measurement) -> None:
        vol = st.volume
        shape = vol.data.shape[:3]
        if m.kind == "ruler":
            a = measure.slice_point_to_voxel(m.view, *m.p0, m.index, shape)
            b = measure.slice_point_to_voxel(m.view, *m.p1, m.index, shape)
            m.mm = measure.distance_mm(vol.affine, a, b)
            # no level note: the ends are continuous positions (never rounded to the level's
            # voxels) and a level's affine is level 0's scaled, so the mm are level 0's
            m.text = f"{m.mm:.1f} mm"
            return
        image_shape = slices.shape_of(shape, m.view)
        r0, c0 = (int(round(v)) for v in m.p0)
        r1, c1 = (int(round(v)) for v in m.p1)
        if m.kind == "box":
            mask = measure.box_mask(image_shape, (r0, c0), (r1, c1))
        else:
            mask = measure.circle_mask(image_shape, (r0, c0), (r1, c1),
                                       slices.pixel_spacing(vol.spacing, m.view))
        m.stats = measure.slice_region_statistics(vol, m.view, m.index, mask, units=display_units(vol))
        m.text = m.stats.text() + _level_note(st, m)

    def measure_level0(self, st, m: Measurement) -> None:
        """A box or circle drawn in a brick-cache scene: measured again on level 0 on a thread
        (the coarse figures shown, marked as an estimate, until :meth:`poll_level0` puts the
        level-0 ones in); nothing elsewhere.  An earlier measurement's reading stops."""
        from tagcast.viewer import level0_region

        if m.level0 is not None:
            m.level0.cancel()
        m.level0 = level0_region.start_for(st, m, display_units(st.volume))
        if m.level0 is not None:
            m.text = m.stats.text() + _level_note(st, m)

    def poll_level0(self, st) -> bool:
        """Every frame the region is shown: its text follows its level-0 measurement (True when
        that is done and its figures are in)."""
        m = self.region
        if m is None or m.level0 is None:
            return False
        done = m.level0.result is not None
        if done:
            m.stats = m.level0.result
        m.text = (m.level0.result or m.stats).text() + _level_note(st, m)
        return done

    # ---- the 3D ruler ------------------------------------------------------------------------
    def click_3d(self, st, value, x: float, y: float, width: float, height: float) -> bool:
        """With the ruler, a click in the 3D view on object ``value`` (what the renderer picked)
        sets a ruler end where the ray enters its surface; the second end gives the distance.
        True when the click was the ruler's (not a pick)."""
        if self.tool != "ruler":
            return False
        if value is None or st.labels is None:
            st.status = "ruler: click on an object's surface"
            return True
        origin, direction = measure.pixel_ray(st.camera, x, y, width, height)
        ijk = measure.surface_point(st.labels, st.volume.affine, origin, direction, value)
        if ijk is None:
            return True
        if len(self.ruler_3d) >= 2:
            self.ruler_3d = []
        self.ruler_3d.append(measure.voxel_to_world(st.volume.affine, ijk))
        if len(self.ruler_3d) == 2:
            self.ruler_3d_mm = float(np.linalg.norm(self.ruler_3d[1] - self.ruler_3d[0]))
            st.status = f"3D ruler: {self.ruler_3d_mm:.1f} mm"
        else:
            self.ruler_3d_mm = None
        return True

    def measure_object(self, st, value: int) -> None:
        """Statistics of one object (its voxels in the volume)."""
        self.object_stats = (int(value), measure.object_statistics(st.volume, st.labels, int(value),
                                                                   units=display_units(st.volume)))

    # ---- drawing -----------------------------------------------------------------------------
    def draw_marks(self, imgui, dl, st, view: str, rect) -> None:
        """The ruler line and the region outline of this view's plane, with their results."""
        index = int(st.cursor[slices.fixed_axis(view)])
        rows, cols = slices.shape_of(st.volume.data.shape[:3], view)
        x, y, w, h = rect

        def screen(p):
            return imgui.ImVec2(x + (p[1] + 0.5) / cols * w, y + (p[0] + 0.5) / rows * h)

        for m in (self.ruler, self.region):
            if m is None or m.view != view or m.index != index:
                continue
            a, b = screen(m.p0), screen(m.p1)
            if m.kind == "ruler":
                dl.add_line(a, b, MARK_COLOUR, 2.0)
            elif m.kind == "box":
                dl.add_rect(imgui.ImVec2(min(a.x, b.x), min(a.y, b.y)),
                            imgui.ImVec2(max(a.x, b.x), max(a.y, b.y)), MARK_COLOUR, rounding=0.0, thickness=2.0)
            else:
                dl.add_circle(a, math.hypot(b.x - a.x, b.y - a.y), MARK_COLOUR, num_segments=48, thickness=2.0)
            if m.kind == "ruler" and m.text:
                dl.add_text(imgui.ImVec2(b.x + 4, b.y - 14), MARK_COLOUR, m.text)

    def draw_3d_marks(self, imgui, dl, st, v) -> None:
        """The 3D ruler's ends and line, projected into the 3D view ``v`` (a Rect)."""
        pts = [slices_actions.project(st, p, v.w, v.h) for p in self.ruler_3d]
        pts = [imgui.ImVec2(v.x + p[0], v.y + p[1]) for p in pts if p is not None]
        for p in pts:
            dl.add_circle_filled(p, 4.0, MARK_COLOUR)
        if len(pts) == 2:
            dl.add_line(pts[0], pts[1], MARK_COLOUR, 2.0)
            if self.ruler_3d_mm is not None:
                dl.add_text(imgui.ImVec2(pts[1].x + 6, pts[1].y - 14), MARK_COLOUR,
                            f"{self.ruler_3d_mm:.1f} mm")
