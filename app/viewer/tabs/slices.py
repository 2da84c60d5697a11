"""The Slices tab."""

from __future__ import annotations

from tagcast.model import slices
from tagcast.model.state import ViewerState
from tagcast.viewer import disabled
from tagcast.viewer.glyphs import on_screen
from tagcast.viewer.hover import voxel_text
from tagcast.viewer.actions import scene
from tagcast.viewer.actions import slices as slices_actions
from tagcast.viewer.tabs.base import Tab


class SlicesTab(Tab):
    """The Slices tab: window/level, label overlay and outline, crosshair, the three planes."""

    name = "Slices"

    def __init__(self, panel):
        super().__init__(panel)
        self.plane_numbers: dict[str, int] = {}   # the number each plane slider shows
        self.readout = ""                           # the crosshair line as last drawn
        self.readout_pending = False                # it waits for a file read (brick cache)
        self._units = (None, "")                    # (volume revision, its intensity unit)

    def draw(self, imgui, st: ViewerState, frame) -> None:
        changed, v = imgui.checkbox("show slice views", st.show_slices)
        if changed:
            st.show_slices = v
        changed, w = imgui.drag_float("window", st.window, max(1.0, st.window / 200), 1.0, 1e6, "%.0f")
        self._rect(imgui, "window")
        if changed:
            slices_actions.set_window_level(st, w, st.level)
        changed, lvl = imgui.drag_float("level", st.level, max(1.0, st.window / 200), -1e6, 1e6, "%.0f")
        if changed:
            slices_actions.set_window_level(st, st.window, lvl)
        self._wl_presets(imgui, st)
        changed, v = imgui.checkbox("label overlay", st.show_overlay)
        self._rect(imgui, "overlay")
        if changed:
            slices_actions.set_overlay(st, show=v)
        changed, v = imgui.checkbox("outline", st.overlay_outline)
        self._rect(imgui, "outline")
        if changed:
            slices_actions.set_overlay(st, outline=v)
        changed, v = imgui.slider_float("overlay alpha", st.overlay_alpha, 0.0, 1.0)
        if changed:
            slices_actions.set_overlay(st, alpha=v)
        changed, v = imgui.checkbox("crosshair", st.show_crosshair)
        if changed:
            st.show_crosshair = v
        if st.volume is not None:
            for view in ("axial", "coronal", "sagittal"):
                # 1-based like the slice view's header ("axial 42/192" over plane index 41);
                # level-0 planes in a brick-cache scene
                number, count = slices_actions.plane_position(st, view)
                self.plane_numbers[view] = number
                changed, i = imgui.slider_int(view, number, 1, count)
                self._rect(imgui, f"plane:{view}")
                if changed:
                    slices_actions.set_plane(st, view, i)
            if self._units[0] != st.volume_revision:   # looks_like_ct reads the value range
                from tagcast.viewer.slice_tools import display_units

                self._units = (st.volume_revision, display_units(st.volume))
            self.readout = crosshair_readout(st, self._units[1], read=False)
            self.readout_pending = self.readout.endswith("reading…")
            imgui.text_wrapped(on_screen(self.readout))   # the font has no '…' (reading…)
            self._rect(imgui, "readout")
            self._measure(imgui, st, frame)
        imgui.push_style_color(imgui.Col_.text, imgui.get_style_color_vec4(imgui.Col_.text_disabled))
        imgui.text_wrapped("slice views: right-drag window/level, Ctrl+wheel zoom, middle-drag pan")
        imgui.pop_style_color()

    def _wl_presets(self, imgui, st: ViewerState) -> None:
        """Window/level presets (HU) and 'auto' (the data's 1st-99th percentiles)."""
        imgui.text("W/L:")
        for i, name in enumerate(("auto",) + tuple(slices.WL_PRESETS)):
            if i % 4:
                imgui.same_line()
            if imgui.small_button(f"{name}##wl"):
                if name == "auto" and st.volume is not None:
                    slices_actions.set_window_level(st, *scene.default_window_level(st.volume))
                elif name != "auto":
                    slices_actions.set_window_level(st, *slices.WL_PRESETS[name])
            self._rect(imgui, f"wl:{name}")

    def _delete_button(self, imgui, st: ViewerState, tools, which: str) -> None:
        """A small "x" before a measurement's line: deletes it."""
        if imgui.small_button(f"x##delete-{which}"):
            tools.delete(st, which)
        self._rect(imgui, f"measure:delete:{which}")
        if imgui.is_item_hovered():
            imgui.set_tooltip("delete this measurement")
        imgui.same_line()

    def _measure(self, imgui, st: ViewerState, frame) -> None:
        """The measuring tools (drawn in the slice views; the ruler also takes two clicks on
        surfaces in the 3D view) and their results; statistics of the selected object."""
        tools = frame.slice_views
        imgui.separator_text("measure")
        for name in ("none", "ruler", "box", "circle"):
            if name != "none":
                imgui.same_line()
            if imgui.radio_button(f"{name}##tool", tools.tool == name):
                tools.set_tool(st, name)
            self._rect(imgui, f"tool:{name}")
        tools.poll_level0(st)          # a brick-cache scene's box/circle: level 0's once read
        for which, m in (("ruler", tools.ruler), ("region", tools.region)):
            if m is not None and m.text:
                self._delete_button(imgui, st, tools, which)
                imgui.text_wrapped(f"{m.kind} ({m.view} {m.index + 1}): {m.text}")
        if tools.ruler_3d:
            self._delete_button(imgui, st, tools, "3d")
            imgui.text("3D ruler: " + (f"{tools.ruler_3d_mm:.1f} mm" if tools.ruler_3d_mm is not None
                                       else "click a second surface point"))
        why = ("no labels: open a label file, or make an object in the Edit tab" if st.labels is None
               else None if st.selection else
               "select an object first: click it in a view or its row in the Objects tab")
        disabled.begin(imgui, why)
        if imgui.button("Statistics of the selected object"):
            tools.measure_object(st, min(st.selection))
        self._rect(imgui, "object_stats")
        disabled.end(imgui, self.panel, why, "object_stats", line=True)
        if tools.object_stats is not None:
            v, stats = tools.object_stats
            entry = st.lut.entries.get(v)
            imgui.text_wrapped(f"{v} {entry.name if entry else ''}: {stats.text()}")


def crosshair_readout(st: ViewerState, units: str | None = None, *, read: bool = True) -> str:
    """The crosshair line: voxel (1-based, as the plane sliders and slice headers count),
    intensity (with units) and the object there by number and name, e.g. ``voxel (21, 32, 13):
    54 HU, label 18 right kidney`` for the voxel at index (20, 31, 12).

    In a brick-cache scene the level-0 voxel is read from the file: here (``read``: scripts,
    tests) or, for the Slices tab's frame (``read=False``), on the reader thread — the line
    says ``voxel (…): reading…`` until its chunks arrive, the frame never waits for the disk."""
    from tagcast.viewer.fine_levels import fine_levels

    fine = fine_levels(st)      # a brick-cache scene: the level-0 voxel, read from the file
    ijk = tuple(int(x) for x in (st.cursor if fine is None else fine.cursor(st)))
    if fine is None:
        value, label = st.volume.data[ijk], None
    else:
        got = fine.voxel(ijk) if read else fine.voxel_or_request(ijk, "crosshair")
        if got is None:
            shown = "(" + ", ".join(str(i + 1) for i in ijk) + ")"
            return f"voxel {shown}: " + (fine.read_failure(ijk) or "reading…")
        value, label = got
    if units is None:
        units = str((st.volume.metadata or {}).get("units", "") or "")
    if st.labels is None:
        label = None
    elif fine is None:
        c = int(st.labels.ids[ijk])
        label = int(st.labels.values[c]) if c else 0
    else:
        label = int(label or 0)
    return voxel_text(st, ijk, value, label, units)
