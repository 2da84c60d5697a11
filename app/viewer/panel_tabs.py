"""The panel's Render, Slices and Segment tabs (ImGui widgets only; see :mod:`app.panel`).

Mixed into :class:`app.panel.Panel`; every widget change becomes a call in :mod:`app.actions`.
The Render tab holds the transfer-function editor: points drawn over the log intensity
histogram, dragged with the mouse (a point stays between its neighbours).
"""

from __future__ import annotations

from dataclasses import fields as dc_fields

import numpy as np

from tagcast.viewer import actions
from tagcast.model.render_settings import NORMAL_SOURCES, SAMPLING_MODES
from tagcast.model.state import ViewerState


def _rgba_u32(rgba) -> int:
    r, g, b, a = (int(max(0, min(1, c)) * 255 + 0.5) for c in rgba)
    return (a << 24) | (b << 16) | (g << 8) | r


class RenderTabs:
    """Render, Slices and Segment tabs; expects Panel's helpers (_rect, _texture, ...)."""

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
                from tagcast.segmentation import SegmentParams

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
            from tagcast.segmentation.params import _CHOICES as choices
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
        from tagcast.model import slices
        from tagcast.viewer.segment_job import preview_slice

        k_index = int(st.cursor[2])
        img = slices.extract(st.volume.data, "axial", k_index).astype(np.float32)
        try:
            res = preview_slice(img, self.k, self._params(),
                                spacing=slices.pixel_spacing(st.volume.spacing, "axial"))
        except Exception as err:  # noqa: BLE001 - a failed preview is a message, not a crash
            st.error = f"preview failed: {err}"
            return
        lab = np.asarray(res.labels)
        from tagcast.model.lut import default_colour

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
        from tagcast.viewer.segment_job import som_image

        try:
            self.som_rgba = som_image(cb)
        except Exception:  # noqa: BLE001 - an odd codebook shape: no picture
            self.som_rgba = None

    def _start_job(self, st: ViewerState) -> None:
        from tagcast.viewer.segment_job import SegmentJob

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
            from tagcast.model.labels import labels_from_array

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

