"""The ImGui side panel: widgets only.  Every widget change becomes a call in :mod:`app.actions`.

Tabs: **Objects** (the LUT table: colour, opacity, name, visible, solo, mode, voxels, mL;
filter; show/hide/invert; select all/none/invert; centre on selection; undo/redo; load/save LUT),
**Render** (sampling mode, step, early termination, shading and light, context + transfer
function editor over the intensity histogram with CT presets, clip box, background, cost heat
map, drag resolution), **Slices** (window/level, overlay alpha/outline, crosshair, planes),
**Segment** (parameters, preview on this slice, run on the volume with per-phase progress and
cancel, SOM map, save labels) and **File** (open volume/labels by path, file dialog, recent files).

The Render, Slices and Segment tabs live in :mod:`app.panel_tabs` (mixed into :class:`Panel`).
The panel records the screen rectangle of its main widgets in :attr:`Panel.rects` (name →
(x0, y0, x1, y1)) so headless tests can click exactly where a user would.
"""

from __future__ import annotations

import os

import numpy as np

from tagcast.viewer import actions
from tagcast.model.lut import OBJECT_MODES
from tagcast.viewer.panel_tabs import RenderTabs
from tagcast.model.state import ViewerState

TABS = ("Objects", "Render", "Slices", "Segment", "File")

HELP = """Mouse in the 3D view: left-drag orbits, right/middle or Shift+left drag pans,
wheel zooms, click picks an object (Ctrl+click adds to the selection).
Slice views: click moves the crosshair and picks, wheel scrolls the planes.
Keys: 1-6 or A P L R S I standard views (anterior, posterior, left, right, superior,
inferior), Home or 0 resets, C centres on the selection, F12 or F2 saves a screenshot,
Tab or H hides/shows the panel, Ctrl+Z undo, Ctrl+Y or Ctrl+Shift+Z redo.
Drop a volume, label or LUT file on the window to open it."""


class Panel(RenderTabs):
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
            from tagcast.model.state import RecentFiles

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
