"""The Render tab.  Its transfer-function editor draws the points over the log intensity
histogram; a dragged point stays between its neighbours."""

from __future__ import annotations

import numpy as np
from tagcast.model.render_settings import NORMAL_SOURCES, SAMPLING_MODES
from tagcast.model.state import ViewerState
from tagcast.model.transfer_functions import CT_PRESETS
from tagcast.viewer.actions import popup, render_settings
from tagcast.viewer.tabs.base import Tab, rgba_u32


class RenderTab(Tab):
    """The Render tab: sampling mode, step, shading, light, heat map, drag resolution, clip box,
    context, CT presets and the transfer-function editor over the intensity histogram."""

    name = "Render"

    def __init__(self, panel):
        super().__init__(panel)
        self._hist = None
        self._hist_key = None

    def draw(self, imgui, st: ViewerState, frame) -> None:
        s = st.settings

        def set_(**kw):
            popup.report(st, lambda _st, **k: render_settings.set_setting(_st, **k), **kw)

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
        for name in CT_PRESETS:
            imgui.same_line()
            if imgui.small_button(name):
                render_settings.apply_ct_preset(st, name)
            self._rect(imgui, f"preset:{name}")
        self._tf_editor(imgui, st)
        self._tf_files(imgui, st)

    def _histogram(self, st: ViewerState):
        key = st.volume_revision
        if self._hist_key != key and st.volume is not None:
            counts, edges = render_settings.intensity_histogram(st.volume, 128)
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
        pts = render_settings.transfer_function_points(st)  # the default ramp's points when None

        def to_screen(value, alpha):
            x = p0.x + (value - lo) / (hi - lo or 1.0) * size.x
            y = p0.y + (1.0 - alpha) * size.y
            return imgui.ImVec2(min(max(x, p0.x), p0.x + size.x), y)

        for a, b in zip(pts, pts[1:]):
            dl.add_line(to_screen(a[0], a[4]), to_screen(b[0], b[4]), 0xFFFFFFFF, 1.5)
        io = imgui.get_io()
        for i, p in enumerate(render_settings.transfer_function_points(st)):  # as edited above
            c = to_screen(p[0], p[4])
            dl.add_circle_filled(c, 5.0, rgba_u32((p[1], p[2], p[3], 1.0)))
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
                popup.report(st, render_settings.set_tf_point, i,
                               (value, p[1], p[2], p[3], float(np.clip(alpha, 0, 1))))
                break
            if imgui.is_item_clicked(1):
                render_settings.remove_tf_point(st, i)
                break
        imgui.set_cursor_screen_pos(imgui.ImVec2(p0.x, p0.y + size.y + 4))
        hovered = (p0.x <= io.mouse_pos.x < p0.x + size.x and p0.y <= io.mouse_pos.y < p0.y + size.y)
        if hovered and imgui.is_mouse_double_clicked(0):
            render_settings.add_tf_point(st, lo + (io.mouse_pos.x - p0.x) / size.x * (hi - lo))
        # wrapped in the panel's width: a one-line hint was cut at the right edge
        imgui.push_style_color(imgui.Col_.text, imgui.get_style_color_vec4(imgui.Col_.text_disabled))
        imgui.text_wrapped(f"{lo:.0f} to {hi:.0f}; drag points, double-click adds, right-click removes")
        imgui.pop_style_color()
        self._rect(imgui, "tf_hint")
        for i, p in enumerate(render_settings.transfer_function_points(st)):  # as edited above
            imgui.push_id(f"tfc{i}")
            changed, col = imgui.color_edit4(f"{p[0]:.0f}", list(p[1:]), imgui.ColorEditFlags_.no_inputs)
            if changed:
                popup.report(st, render_settings.set_tf_point, i, (p[0], *col))
            imgui.pop_id()
            if i % 4 != 3:
                imgui.same_line()
        imgui.new_line()

    def _tf_files(self, imgui, st: ViewerState) -> None:
        """Load / save the transfer function as JSON {"points": [[value, r, g, b, a], …]}."""
        paths = self.panel.paths
        imgui.set_next_item_width(-140)
        _, paths["tf"] = imgui.input_text("##tfpath", paths["tf"])
        self._rect(imgui, "tf_path")
        imgui.same_line()
        if imgui.button("Load TF"):
            if paths["tf"]:
                popup.report(st, render_settings.load_tf_file, paths["tf"])
            else:
                self.panel.open_dialog("tf", "Load a transfer function", ["JSON", "*.json", "All files", "*"])
        self._rect(imgui, "load_tf")
        imgui.same_line()
        if imgui.button("Save TF"):
            if paths["tf"]:
                popup.report(st, render_settings.save_tf_file, paths["tf"], force=self.panel.force_overwrite)
            else:
                self.panel.save_dialog("save_tf", "Save the transfer function")
        self._rect(imgui, "save_tf")
