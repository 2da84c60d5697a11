"""The ImGui side panel: widgets only.  Every widget change becomes a call in :mod:`app.actions`.

Tabs: **Objects** (the LUT table: colour, opacity, name, visible, solo, mode, voxels, mL;
filter; show/hide/invert; select all/none/invert; centre on selection; undo/redo; load/save LUT),
**Render** (sampling mode, step, early termination, shading and light, context + transfer
function editor over the intensity histogram with CT presets, clip box, background, cost heat
map, drag resolution), **Slices** (window/level, overlay alpha/outline, crosshair, planes),
**Segment** (parameters, preview on this slice, run on the volume with per-phase progress and
cancel, SOM map, save labels) and **File** (open volume/labels by path, file dialog, recent files).

The panel records the screen rectangle of its main widgets in :attr:`Panel.rects` (name →
(x0, y0, x1, y1)) so headless tests can click exactly where a user would.
"""

from __future__ import annotations

import os
from dataclasses import fields as dc_fields

import numpy as np

from . import actions
from .lut import OBJECT_MODES
from .render_settings import NORMAL_SOURCES, SAMPLING_MODES
from .state import ViewerState

TABS = ("Objects", "Render", "Slices", "Segment", "File")

HELP = """Mouse in the 3D view: left-drag orbits, right/middle or Shift+left drag pans,
wheel zooms, click picks an object (Ctrl+click adds to the selection).
Slice views: click moves the crosshair and picks, wheel scrolls the planes.
Keys: 1-6 or A P L R S I standard views (anterior, posterior, left, right, superior,
inferior), Home or 0 resets, C centres on the selection, F12 or F2 saves a screenshot,
Tab or H hides/shows the panel, Ctrl+Z undo, Ctrl+Y or Ctrl+Shift+Z redo.
Drop a volume, label or LUT file on the window to open it."""


def _rgba_u32(rgba) -> int:
    r, g, b, a = (int(max(0, min(1, c)) * 255 + 0.5) for c in rgba)
    return (a << 24) | (b << 16) | (g << 8) | r


class Panel:
    """Draws the panel; keeps only UI-side bits (pending dialogs, the running segmentation job,
    text being typed, SOM texture) — the data lives in the ViewerState."""

    def __init__(self):
        self.rects: dict[str, tuple[float, float, float, float]] = {}
        self.scroll_to: int | None = None
        self.tab: str | None = None           # force a tab open (tests, drag-and-drop)
        self.paths = {"volume": "", "labels": "", "lut": "", "save_labels": "", "save_lut": ""}
        self.force_overwrite = False
        self._dialog = None                   # (purpose, pfd object)
        self.dialog_message = None
        self.job = None                       # SegmentJob
        self.k = 5
        self.seg_params = None
        self.preview = None                   # RGBA preview of the last slice segmentation
        self._preview_tex = None
        self._som_tex = None
        self.som_rgba = None
        self._hist = None
        self._hist_key = None

    # ---- helpers -----------------------------------------------------------------------------
    def _rect(self, imgui, name: str) -> None:
        a, b = imgui.get_item_rect_min(), imgui.get_item_rect_max()
        self.rects[name] = (a.x, a.y, b.x, b.y)

    def _seal_if_released(self, imgui, st: ViewerState) -> None:
        if imgui.is_item_deactivated():
            actions.seal(st)

    def _texture(self, frame, attr: str, rgba: np.ndarray):
        """(Re)upload an RGBA picture into a texture owned by the panel."""
        import moderngl

        tex = getattr(self, attr)
        size = (rgba.shape[1], rgba.shape[0])
        if tex is None or tex.size != size:
            if tex is not None:
                tex.release()
            tex = frame.ctx.texture(size, 4)
            tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            setattr(self, attr, tex)
        tex.write(np.ascontiguousarray(rgba).tobytes())
        return tex

    # ---- the panel ---------------------------------------------------------------------------
    def draw(self, st: ViewerState, frame, rect) -> None:
        from imgui_bundle import imgui

        if rect.w < 1 or rect.h < 1:
            return
        imgui.set_next_window_pos(imgui.ImVec2(rect.x, rect.y))
        imgui.set_next_window_size(imgui.ImVec2(rect.w, rect.h))
        flags = (imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_resize
                 | imgui.WindowFlags_.no_collapse | imgui.WindowFlags_.no_saved_settings)
        imgui.begin("tagcast", None, flags)
        if imgui.button("Undo"):
            actions.undo(st)
        self._rect(imgui, "undo")
        imgui.same_line()
        if imgui.button("Redo"):
            actions.redo(st)
        self._rect(imgui, "redo")
        imgui.same_line()
        imgui.text_disabled(f"{len(st.history.undo_stack)}/{len(st.history.redo_stack)}")
        imgui.same_line()
        imgui.text_disabled("(?)")
        if imgui.is_item_hovered():
            imgui.set_tooltip(HELP)
        stats = frame.last_render_stats
        if stats is not None:
            imgui.same_line()
            imgui.text_disabled(f"3D {stats.cpu_ms:.0f} ms cpu {stats.size[0]}x{stats.size[1]}")
        if st.status:
            imgui.text_wrapped(st.status)
        if self.dialog_message:
            st.status, self.dialog_message = self.dialog_message, None
        if imgui.begin_tab_bar("tabs"):
            for name in TABS:
                flag = imgui.TabItemFlags_.set_selected if self.tab == name else 0
                opened, _ = imgui.begin_tab_item(name, None, flag)
                self._rect(imgui, f"tab:{name}")
                if opened:
                    getattr(self, f"_tab_{name.lower()}")(imgui, st, frame)
                    imgui.end_tab_item()
            imgui.end_tab_bar()
        self.tab = None
        imgui.end()

    def poll(self, st: ViewerState) -> None:
        """Every frame, panel shown or not: a finished file dialog or segmentation run is applied."""
        self._poll_dialog(st)
        self._poll_job(st)

    def draw_popups(self, st: ViewerState) -> None:
        """The error popup: a bad file says what is wrong; OK closes it and the app goes on."""
        from imgui_bundle import imgui

        if st.error and not imgui.is_popup_open("Error"):
            imgui.open_popup("Error")
        opened, _ = imgui.begin_popup_modal("Error", None, imgui.WindowFlags_.always_auto_resize)
        if opened:
            imgui.push_text_wrap_pos(imgui.get_font_size() * 35)
            imgui.text_wrapped(st.error or "")
            imgui.pop_text_wrap_pos()
            if imgui.button("OK", imgui.ImVec2(120, 0)) or imgui.is_key_pressed(imgui.Key.escape):
                st.error = None
                imgui.close_current_popup()
            self._rect(imgui, "error_ok")
            imgui.end_popup()

    # ---- Objects -----------------------------------------------------------------------------
    def _tab_objects(self, imgui, st: ViewerState, frame) -> None:
        imgui.set_next_item_width(-1)
        changed, text = imgui.input_text_with_hint("##filter", "filter by name or label", st.filter_text)
        self._rect(imgui, "filter")
        if changed:
            actions.set_filter(st, text)
        imgui.text("show:")
        for label, fn in (("all##show", actions.focus_all), ("none##show", actions.focus_none),
                          ("invert##show", actions.focus_invert)):
            imgui.same_line()
            if imgui.small_button(label):
                fn(st)
            self._rect(imgui, "show_" + label.split("#")[0])
        imgui.same_line()
        imgui.text("  select:")
        for label, fn in (("all##sel", actions.select_all), ("none##sel", actions.select_none),
                          ("invert##sel", actions.select_invert)):
            imgui.same_line()
            if imgui.small_button(label):
                fn(st)
            self._rect(imgui, "select_" + label.split("#")[0])
        if st.selection:
            if imgui.button("Centre on selection"):
                actions.centre_on(st, min(st.selection))
            self._rect(imgui, "centre")
            imgui.same_line()
            imgui.text_disabled(", ".join(str(v) for v in sorted(st.selection)[:6]))
        rows = actions.filtered_values(st)
        stats = st.object_stats()
        table_flags = (imgui.TableFlags_.row_bg | imgui.TableFlags_.borders_inner_v
                       | imgui.TableFlags_.scroll_y | imgui.TableFlags_.sizing_fixed_fit)
        # leave room under the table for the count, the LUT file row, its hint and the presets
        footer = 4 * imgui.get_frame_height_with_spacing() + 4
        height = max(120.0, imgui.get_content_region_avail().y - footer)
        imgui.push_style_var(imgui.StyleVar_.cell_padding, imgui.ImVec2(2, 2))
        if imgui.begin_table("objects", 9, table_flags, imgui.ImVec2(0, height)):
            for name, w in (("id", 24), ("##col", 18), ("alpha", 42), ("name", 0), ("##vis", 18),
                            ("solo", 30), ("mode", 50), ("voxels", 48), ("mL", 42)):
                fl = imgui.TableColumnFlags_.width_stretch if w == 0 else imgui.TableColumnFlags_.width_fixed
                imgui.table_setup_column(name, fl, float(w) * frame.ui_scale)
            imgui.table_setup_scroll_freeze(0, 1)
            imgui.table_headers_row()
            clipper = imgui.ListClipper()
            clipper.begin(len(rows))
            scroll_row = rows.index(self.scroll_to) if self.scroll_to in rows else None
            if scroll_row is not None:
                clipper.include_item_by_index(scroll_row)
            while clipper.step():
                for r in range(clipper.display_start, clipper.display_end):
                    self._object_row(imgui, st, rows[r], stats, scroll_row == r)
            imgui.end_table()
        imgui.pop_style_var()
        self.scroll_to = None
        imgui.text(f"{len(rows)} of {len(st.object_values())} objects")
        self._lut_files(imgui, st)

    def _object_row(self, imgui, st: ViewerState, v: int, stats, scroll_here: bool) -> None:
        e = st.entry(v)
        imgui.table_next_row()
        imgui.push_id(str(v))
        imgui.table_next_column()
        clicked, _ = imgui.selectable(str(v), v in st.selection,
                                      imgui.SelectableFlags_.span_all_columns
                                      | imgui.SelectableFlags_.allow_overlap)
        self._rect(imgui, f"row:{v}")
        if clicked:
            actions.select(st, v, add=imgui.get_io().key_ctrl)
        if scroll_here:
            imgui.set_scroll_here_y(0.5)
        imgui.table_next_column()
        changed, col = imgui.color_edit4("##rgba", list(e.rgba),
                                         imgui.ColorEditFlags_.no_inputs | imgui.ColorEditFlags_.no_label
                                         | imgui.ColorEditFlags_.alpha_bar)
        self._rect(imgui, f"colour:{v}")
        if changed:
            actions.set_colour(st, v, tuple(float(c) for c in col))
        self._seal_if_released(imgui, st)
        imgui.table_next_column()
        imgui.set_next_item_width(-1)
        changed, alpha = imgui.slider_float("##alpha", float(e.rgba[3]), 0.0, 1.0, "%.2f")
        self._rect(imgui, f"alpha:{v}")
        if changed:
            actions.set_opacity(st, v, alpha)
        self._seal_if_released(imgui, st)
        imgui.table_next_column()
        imgui.set_next_item_width(-1)
        changed, name = imgui.input_text("##name", e.name)
        self._rect(imgui, f"name:{v}")
        if changed:
            actions.rename(st, v, name)
        self._seal_if_released(imgui, st)
        imgui.table_next_column()
        changed, vis = imgui.checkbox("##vis", e.visible)
        self._rect(imgui, f"visible:{v}")
        if changed:
            actions.set_visible(st, v, vis)
        imgui.table_next_column()
        if imgui.small_button("solo"):
            actions.solo(st, v)
        self._rect(imgui, f"solo:{v}")
        imgui.table_next_column()
        imgui.set_next_item_width(-1)
        changed, idx = self._combo(imgui, "##mode", OBJECT_MODES.index(e.mode), OBJECT_MODES,
                                   f"mode:{v}")
        self._rect(imgui, f"mode:{v}")
        if changed:
            actions.set_mode(st, v, OBJECT_MODES[idx])
        c = self._compact(st, v)
        imgui.table_next_column()
        imgui.text(f"{int(stats.counts[c])}" if c is not None else "-")
        imgui.table_next_column()
        imgui.text(f"{stats.ml[c]:.1f}" if c is not None else "-")
        imgui.pop_id()

    @staticmethod
    def _compact(st: ViewerState, value: int) -> int | None:
        """Compact ID of a label value in the current labels (None: not in the labels)."""
        if st.labels is None:
            return None
        vals = st.labels.values
        i = int(np.searchsorted(vals[1:], value)) + 1
        return i if i < len(vals) and vals[i] == value else None

    def _combo(self, imgui, label, current: int, items, name: str = "") -> tuple[bool, int]:
        """A compact combo without the arrow button (for table cells); the open list's items are
        recorded in ``rects`` as ``name=item``."""
        changed, new = False, current
        if imgui.begin_combo(label, items[current], imgui.ComboFlags_.no_arrow_button):
            for i, item in enumerate(items):
                if imgui.selectable(item, i == current)[0] and i != current:
                    changed, new = True, i
                if name:
                    self._rect(imgui, f"{name}={item}")
            imgui.end_combo()
        return changed, new

    def _lut_files(self, imgui, st: ViewerState) -> None:
        imgui.set_next_item_width(-150)
        _, self.paths["lut"] = imgui.input_text("##lutpath", self.paths["lut"])
        self._rect(imgui, "lut_path")
        imgui.same_line()
        if imgui.button("Load LUT"):
            if self.paths["lut"]:
                actions.report(st, actions.load_lut_file, self.paths["lut"])
            else:
                self._open_dialog("lut", "Load a lookup table",
                                  ["LUT files", "*.json *.ctbl *.txt *.lut *.label", "All files", "*"])
        self._rect(imgui, "load_lut")
        imgui.same_line()
        if imgui.button("Save LUT"):
            if self.paths["lut"]:
                actions.report(st, actions.save_lut_file, self.paths["lut"], force=self.force_overwrite)
            else:
                self._save_dialog("save_lut", "Save the lookup table")
        self._rect(imgui, "save_lut")
        imgui.text_disabled(".json = tagcast, .ctbl/.txt = Slicer, .label = ITK-SNAP")
        imgui.text("presets:")
        for name in actions.LUT_PRESETS:
            imgui.same_line()
            if imgui.small_button(f"{name}##lutpreset"):
                actions.report(st, actions.apply_lut_preset, name)
            self._rect(imgui, f"lut_preset:{name}")

    # ---- Render ------------------------------------------------------------------------------
    def _tab_render(self, imgui, st: ViewerState, frame) -> None:
        s = st.settings

        def set_(**kw):
            actions.report(st, lambda _st, **k: actions.set_setting(_st, **k), **kw)

        changed, idx = imgui.combo("sampling", SAMPLING_MODES.index(s.mode), list(SAMPLING_MODES))
        self._rect(imgui, "sampling")
        if changed:
            set_(mode=SAMPLING_MODES[idx])
        changed, v = imgui.slider_float("step (voxels)", s.step, 0.25, 4.0, "%.2f")
        if changed:
            set_(step=v)
        changed, v = imgui.slider_float("early termination", s.ert_threshold, 0.5, 1.0, "%.3f")
        if changed:
            set_(ert_threshold=v)
        changed, v = imgui.checkbox("space skipping", s.skip)
        if changed:
            set_(skip=v)
        changed, v = imgui.checkbox("shading", s.shading)
        self._rect(imgui, "shading")
        if changed:
            set_(shading=v)
        if s.shading:
            changed, v = imgui.slider_float3("light", list(s.light_dir), -1.0, 1.0)
            if changed and any(v):
                set_(light_dir=tuple(v))
            changed, idx = imgui.combo("normals", NORMAL_SOURCES.index(s.normals_from), list(NORMAL_SOURCES))
            if changed:
                set_(normals_from=NORMAL_SOURCES[idx])
            for name in ("ambient", "diffuse", "specular"):
                changed, v = imgui.slider_float(name, getattr(s, name), 0.0, 1.0)
                if changed:
                    set_(**{name: v})
        changed, v = imgui.checkbox("cost heat map", s.cost_view)
        self._rect(imgui, "cost_view")
        if changed:
            set_(cost_view=v)
        changed, v = imgui.color_edit4("background", list(s.background), imgui.ColorEditFlags_.no_inputs)
        if changed:
            set_(background=tuple(v))
        imgui.separator_text("while dragging")
        changed, v = imgui.slider_float("resolution##drag", st.drag_scale, 0.1, 1.0, "%.2f")
        self._rect(imgui, "drag_scale")
        if changed:
            st.drag_scale = float(v)
        changed, v = imgui.slider_float("min step##drag", st.drag_step, 0.25, 4.0, "%.2f")
        if changed:
            st.drag_step = float(v)
        imgui.same_line()
        changed, v = imgui.checkbox("shading##drag", st.drag_shading)
        if changed:
            st.drag_shading = bool(v)
        imgui.separator_text("clip box (fraction of each axis)")
        changed, lo = imgui.slider_float3("min", list(s.clip_min), 0.0, 1.0)
        if changed:
            set_(clip_min=tuple(min(a, b - 0.01) for a, b in zip(lo, s.clip_max)))
        changed, hi = imgui.slider_float3("max", list(s.clip_max), 0.0, 1.0)
        if changed:
            set_(clip_max=tuple(max(a, b + 0.01) for a, b in zip(hi, s.clip_min)))
        if imgui.small_button("reset clip"):
            set_(clip_min=(0.0, 0.0, 0.0), clip_max=(1.0, 1.0, 1.0))
        imgui.separator_text("context (anonymous voxels)")
        changed, v = imgui.checkbox("show context", s.context)
        self._rect(imgui, "context")
        if changed:
            set_(context=v)
        imgui.same_line()
        imgui.set_next_item_width(-1)
        changed, v = imgui.slider_float("##ctxop", s.context_opacity, 0.0, 1.0, "opacity %.2f")
        if changed:
            set_(context_opacity=v)
        imgui.text("CT presets:")
        for name in actions.CT_PRESETS:
            imgui.same_line()
            if imgui.small_button(name):
                actions.apply_ct_preset(st, name)
            self._rect(imgui, f"preset:{name}")
        self._tf_editor(imgui, st)

    def _histogram(self, st: ViewerState):
        key = st.volume_revision
        if self._hist_key != key and st.volume is not None:
            counts, edges = actions.intensity_histogram(st.volume, 128)
            self._hist = (np.log1p(counts).astype(np.float32), edges)
            self._hist_key = key
        return self._hist

    def _tf_editor(self, imgui, st: ViewerState) -> None:
        """Transfer-function points drawn over the log intensity histogram: drag a point to move
        it (x = value, between its neighbours; y = opacity), right-click a point to remove it,
        double-click to add one."""
        hist = self._histogram(st)
        if hist is None:
            return
        counts, edges = hist
        lo, hi = float(edges[0]), float(edges[-1])
        width = imgui.get_content_region_avail().x
        size = imgui.ImVec2(width, 110)
        p0 = imgui.get_cursor_screen_pos()
        imgui.set_next_item_allow_overlap()  # the point handles drawn over it must get the mouse
        imgui.plot_histogram("##hist", counts, graph_size=size)
        self._rect(imgui, "tf_editor")
        dl = imgui.get_window_draw_list()
        pts = st.settings.transfer_function

        def to_screen(value, alpha):
            x = p0.x + (value - lo) / (hi - lo or 1.0) * size.x
            y = p0.y + (1.0 - alpha) * size.y
            return imgui.ImVec2(min(max(x, p0.x), p0.x + size.x), y)

        for a, b in zip(pts, pts[1:]):
            dl.add_line(to_screen(a[0], a[4]), to_screen(b[0], b[4]), 0xFFFFFFFF, 1.5)
        io = imgui.get_io()
        for i, p in enumerate(pts):
            c = to_screen(p[0], p[4])
            dl.add_circle_filled(c, 5.0, _rgba_u32((p[1], p[2], p[3], 1.0)))
            dl.add_circle(c, 5.0, 0xFFFFFFFF)
            imgui.set_cursor_screen_pos(imgui.ImVec2(c.x - 6, c.y - 6))
            imgui.invisible_button(f"##tfp{i}", imgui.ImVec2(12, 12))
            self._rect(imgui, f"tf_point:{i}")
            if imgui.is_item_active() and (io.mouse_delta.x or io.mouse_delta.y):
                value = lo + (io.mouse_pos.x - p0.x) / size.x * (hi - lo)
                # a point cannot pass its neighbours: the dragged point keeps its index
                left = pts[i - 1][0] if i > 0 else -np.inf
                right = pts[i + 1][0] if i + 1 < len(pts) else np.inf
                value = float(np.clip(value, left, right))
                alpha = 1.0 - (io.mouse_pos.y - p0.y) / size.y
                actions.report(st, actions.set_tf_point, i,
                               (value, p[1], p[2], p[3], float(np.clip(alpha, 0, 1))))
                break
            if imgui.is_item_clicked(1):
                actions.remove_tf_point(st, i)
                break
        imgui.set_cursor_screen_pos(imgui.ImVec2(p0.x, p0.y + size.y + 4))
        hovered = (p0.x <= io.mouse_pos.x < p0.x + size.x and p0.y <= io.mouse_pos.y < p0.y + size.y)
        if hovered and imgui.is_mouse_double_clicked(0):
            actions.add_tf_point(st, lo + (io.mouse_pos.x - p0.x) / size.x * (hi - lo))
        imgui.text_disabled(f"{lo:.0f} to {hi:.0f}; drag points, double-click adds, right-click removes")
        for i, p in enumerate(st.settings.transfer_function):
            imgui.push_id(f"tfc{i}")
            changed, col = imgui.color_edit4(f"{p[0]:.0f}", list(p[1:]), imgui.ColorEditFlags_.no_inputs)
            if changed:
                actions.report(st, actions.set_tf_point, i, (p[0], *col))
            imgui.pop_id()
            if i % 4 != 3:
                imgui.same_line()
        imgui.new_line()

    # ---- Slices ------------------------------------------------------------------------------
    def _tab_slices(self, imgui, st: ViewerState, frame) -> None:
        changed, v = imgui.checkbox("show slice views", st.show_slices)
        if changed:
            st.show_slices = v
        changed, w = imgui.drag_float("window", st.window, max(1.0, st.window / 200), 1.0, 1e6, "%.0f")
        self._rect(imgui, "window")
        if changed:
            actions.set_window_level(st, w, st.level)
        changed, lvl = imgui.drag_float("level", st.level, max(1.0, st.window / 200), -1e6, 1e6, "%.0f")
        if changed:
            actions.set_window_level(st, st.window, lvl)
        changed, v = imgui.checkbox("label overlay", st.show_overlay)
        self._rect(imgui, "overlay")
        if changed:
            actions.set_overlay(st, show=v)
        changed, v = imgui.checkbox("outline", st.overlay_outline)
        self._rect(imgui, "outline")
        if changed:
            actions.set_overlay(st, outline=v)
        changed, v = imgui.slider_float("overlay alpha", st.overlay_alpha, 0.0, 1.0)
        if changed:
            actions.set_overlay(st, alpha=v)
        changed, v = imgui.checkbox("crosshair", st.show_crosshair)
        if changed:
            st.show_crosshair = v
        if st.volume is not None:
            shape = st.volume.data.shape
            for view, axis in (("axial", 2), ("coronal", 1), ("sagittal", 0)):
                changed, i = imgui.slider_int(view, int(st.cursor[axis]), 0, shape[axis] - 1)
                self._rect(imgui, f"plane:{view}")
                if changed:
                    ijk = st.cursor.copy()
                    ijk[axis] = i
                    actions.set_cursor(st, ijk)
            if st.labels is not None:
                c = int(st.labels.ids[tuple(st.cursor)])
                imgui.text(f"crosshair voxel {tuple(int(x) for x in st.cursor)}: label "
                           f"{int(st.labels.values[c]) if c else '-'}")

    # ---- Segment -----------------------------------------------------------------------------
    def _params(self):
        if self.seg_params is None:
            try:
                from segmentation import SegmentParams

                self.seg_params = SegmentParams()
            except Exception:  # noqa: BLE001 - backend not importable: the tab says so
                self.seg_params = False
        return self.seg_params or None

    def _tab_segment(self, imgui, st: ViewerState, frame) -> None:
        params = self._params()
        if params is None:
            imgui.text_wrapped("The segmentation backend is not available in this build.")
            return
        changed, k = imgui.slider_int("k (clusters)", self.k, 2, 16)
        if changed:
            self.k = k
        self._param_widgets(imgui, params)
        busy = self.job is not None and self.job.running
        imgui.begin_disabled(busy or st.volume is None)
        if imgui.button("Preview on this slice"):
            self._preview(st)
        self._rect(imgui, "seg_preview")
        imgui.same_line()
        if imgui.button("Run on the volume"):
            self._start_job(st)
        self._rect(imgui, "seg_run")
        imgui.end_disabled()
        if self.job is not None:
            for name, frac in self.job.snapshot():
                imgui.progress_bar(frac, imgui.ImVec2(-1, 0), f"{name} {frac * 100:.0f}%")
            if busy:
                if imgui.button("Cancel"):
                    self.job.cancel()
                self._rect(imgui, "seg_cancel")
            elif self.job.cancelled:
                imgui.text("cancelled")
            elif self.job.error:
                imgui.text_wrapped(self.job.error)
        if self.preview is not None:
            tex = self._texture(frame, "_preview_tex", self.preview)
            imgui.text("slice preview")
            w = min(imgui.get_content_region_avail().x, 240)
            imgui.image(imgui.ImTextureRef(tex.glo),
                        imgui.ImVec2(w, w * self.preview.shape[0] / self.preview.shape[1]))
        if self.som_rgba is not None:
            tex = self._texture(frame, "_som_tex", self.som_rgba)
            imgui.text("trained SOM map")
            imgui.image(imgui.ImTextureRef(tex.glo), imgui.ImVec2(160, 160))
            self._rect(imgui, "som")
        imgui.separator_text("save labels")
        imgui.set_next_item_width(-90)
        _, self.paths["save_labels"] = imgui.input_text("##savelab", self.paths["save_labels"])
        imgui.same_line()
        imgui.begin_disabled(st.labels is None)
        if imgui.button("Save"):
            if self.paths["save_labels"]:
                actions.report(st, actions.save_labels_file, self.paths["save_labels"],
                               force=self.force_overwrite)
            else:
                self._save_dialog("save_labels", "Save the labels")
        imgui.end_disabled()
        _, self.force_overwrite = imgui.checkbox("overwrite existing files", self.force_overwrite)

    def _param_widgets(self, imgui, params) -> None:
        """Widgets for the SegmentParams fields: choices as combos, bool, int, float; an edit that
        fails the params' own validation is undone and shown under the widgets."""
        try:
            from segmentation.params import _CHOICES as choices
        except ImportError:
            choices = {}
        if not imgui.collapsing_header("parameters"):
            return
        for f in dc_fields(params):
            v = getattr(params, f.name)
            if f.name in choices:
                opts = list(choices[f.name])
                changed, i = imgui.combo(f.name, opts.index(v) if v in opts else 0, opts)
                nv = opts[i]
            elif isinstance(v, bool):
                changed, nv = imgui.checkbox(f.name, v)
            elif isinstance(v, int):
                changed, nv = imgui.input_int(f.name, v)
            elif isinstance(v, float):
                changed, nv = imgui.input_float(f.name, v, 0.0, 0.0, "%.4g")
            else:
                imgui.text_disabled(f"{f.name}: {v!r}")
                continue
            if changed:
                setattr(params, f.name, nv)
                try:
                    params.validate()
                    self.param_error = None
                except Exception as err:  # noqa: BLE001 - SegmentationError: keep the old value
                    setattr(params, f.name, v)
                    self.param_error = str(err)
        if getattr(self, "param_error", None):
            imgui.text_wrapped(self.param_error)

    def _preview(self, st: ViewerState) -> None:
        from . import slices
        from .segment_job import preview_slice

        k_index = int(st.cursor[2])
        img = slices.extract(st.volume.data, "axial", k_index).astype(np.float32)
        try:
            res = preview_slice(img, self.k, self._params(),
                                spacing=slices.pixel_spacing(st.volume.spacing, "axial"))
        except Exception as err:  # noqa: BLE001 - a failed preview is a message, not a crash
            st.error = f"preview failed: {err}"
            return
        lab = np.asarray(res.labels)
        from .lut import default_colour

        uniq = np.unique(lab)
        table = np.zeros((int(uniq.max()) + 1, 4), np.float32)
        for u in uniq:
            if u:
                table[u] = default_colour(int(u))
        grey = slices.window_level(img, st.window, st.level)
        self.preview = slices.overlay(grey, lab.astype(np.int64), table, 0.5)
        cb = getattr(res, "som_codebook", None)
        if cb is not None:
            self._set_som(cb)

    def _set_som(self, cb) -> None:
        from .segment_job import som_image

        try:
            self.som_rgba = som_image(cb)
        except Exception:  # noqa: BLE001 - an odd codebook shape: no picture
            self.som_rgba = None

    def _start_job(self, st: ViewerState) -> None:
        from .segment_job import SegmentJob

        import copy

        # the run gets its own copy: the user may keep editing the parameters while it runs
        params = copy.deepcopy(self._params())
        self.job = SegmentJob(st.volume.data, self.k, params, spacing=st.volume.spacing).start()

    def _poll_job(self, st: ViewerState) -> None:
        job = self.job
        if job is None or not job.done or getattr(job, "_taken", False):
            return
        job._taken = True
        if job.result is not None:
            from .labels import labels_from_array

            res = job.result
            labels = labels_from_array(np.asarray(res.labels), affine=st.volume.affine,
                                       spacing=st.volume.spacing, metadata={"source": "segmentation"})
            actions.report(st, actions.replace_labels, labels, None, "segmentation")
            cb = getattr(res, "som_codebook", None)
            if cb is not None:
                self._set_som(cb)
            st.status = f"segmentation: {labels.n_ids - 1} objects (Ctrl+Z undoes)"
        elif job.error:
            st.error = job.error

    # ---- File --------------------------------------------------------------------------------
    def _tab_file(self, imgui, st: ViewerState, frame) -> None:
        for kind, label in (("volume", "Open volume"), ("labels", "Open labels")):
            imgui.set_next_item_width(-130)
            _, self.paths[kind] = imgui.input_text(f"##{kind}path", self.paths[kind])
            self._rect(imgui, f"{kind}_path")
            imgui.same_line()
            if imgui.button(label, imgui.ImVec2(-1, 0)):
                if self.paths[kind]:
                    fn = actions.open_volume if kind == "volume" else actions.open_labels
                    actions.report(st, fn, self.paths[kind])
                else:
                    self._open_dialog(kind, label, ["Volumes", "*.nii *.nii.gz *.nrrd *.nhdr *.npy *.npz "
                                                    "*.tif *.tiff *.dcm", "All files", "*"])
            self._rect(imgui, f"open_{kind}")
        imgui.text_disabled("empty path: a file dialog; or drop files on the window")
        if st.volume is not None:
            v = st.volume
            imgui.text_wrapped(f"{os.path.basename(v.path) if v.path else 'demo'}: {v.data.shape} "
                               f"{v.data.dtype}, spacing {tuple(round(s, 3) for s in v.spacing)} mm, "
                               f"stored {v.source_orientation}")
        imgui.separator_text("recent files")
        if not st.recent:
            from .state import RecentFiles

            st.recent = RecentFiles().load() or [""]
        for i, p in enumerate(x for x in st.recent if x):
            if imgui.selectable(f"{os.path.basename(p)}##recent{i}", False)[0]:
                actions.report(st, actions.open_path, p)
            if imgui.is_item_hovered():
                imgui.set_tooltip(p)

    # ---- dialogs -----------------------------------------------------------------------------
    DIALOG_HELPERS = ("zenity", "kdialog", "matedialog", "qarma", "yad")

    def _dialog_available(self) -> bool:
        """portable_file_dialogs drives one of these programs on Linux; without one it silently
        returns nothing, so we say so instead (macOS and Windows have native dialogs)."""
        import shutil
        import sys

        if not sys.platform.startswith("linux"):
            return True
        ok = any(shutil.which(h) for h in self.DIALOG_HELPERS)
        if not ok:
            self.dialog_message = ("no file dialog on this system (install zenity or kdialog); "
                                   "type the path in the box and press the button again")
        return ok

    def _open_dialog(self, purpose: str, title: str, filters) -> None:
        if not self._dialog_available():
            return
        from imgui_bundle import portable_file_dialogs as pfd

        self._dialog = (purpose, pfd.open_file(title, os.getcwd(), filters))

    def _save_dialog(self, purpose: str, title: str) -> None:
        if not self._dialog_available():
            return
        from imgui_bundle import portable_file_dialogs as pfd

        self._dialog = (purpose, pfd.save_file(title, os.getcwd()))

    def _poll_dialog(self, st: ViewerState) -> None:
        if self._dialog is None:
            return
        purpose, dlg = self._dialog
        if not dlg.ready(0):
            return
        self._dialog = None
        res = dlg.result()
        path = res[0] if isinstance(res, list) and res else (res if isinstance(res, str) else "")
        if not path:
            return
        fn = {"volume": actions.open_volume, "labels": actions.open_labels,
              "lut": actions.load_lut_file}.get(purpose)
        if fn is not None:
            actions.report(st, fn, path)
        elif purpose == "save_lut":
            actions.report(st, actions.save_lut_file, path, force=self.force_overwrite)
        elif purpose == "save_labels":
            actions.report(st, actions.save_labels_file, path, force=self.force_overwrite)

    def release(self) -> None:
        for attr in ("_preview_tex", "_som_tex"):
            tex = getattr(self, attr)
            if tex is not None:
                tex.release()
                setattr(self, attr, None)
