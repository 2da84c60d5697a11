"""The Slices tab."""

from __future__ import annotations


from tagcast.model import slices
from tagcast.viewer import actions
from tagcast.viewer.tabs.base import Tab
from tagcast.model.state import ViewerState


class SlicesTab(Tab):
    """The Slices tab: window/level, label overlay and outline, crosshair, the three planes."""

    name = "Slices"

    def __init__(self, panel):
        super().__init__(panel)
        self.plane_numbers: dict[str, int] = {}   # the number each plane slider shows
        self.readout = ""                           # the crosshair line as last drawn

    def draw(self, imgui, st: ViewerState, frame) -> None:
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
                # 1-based like the slice view's header ("axial 42/192" over plane index 41)
                number = slices.plane_number(view, st.cursor)
                self.plane_numbers[view] = number
                changed, i = imgui.slider_int(view, number, 1, shape[axis])
                self._rect(imgui, f"plane:{view}")
                if changed:
                    ijk = st.cursor.copy()
                    ijk[axis] = i - 1
                    actions.set_cursor(st, ijk)
            self.readout = crosshair_readout(st)
            imgui.text_wrapped(self.readout)
            self._rect(imgui, "readout")


def crosshair_readout(st: ViewerState) -> str:
    """The crosshair line: voxel, intensity (with units) and the object there by number and name,
    e.g. ``voxel (20, 31, 12): 54 HU, label 18 right kidney``."""
    ijk = tuple(int(x) for x in st.cursor)
    value = st.volume.data[ijk]
    units = str((st.volume.metadata or {}).get("units", "") or "")
    text = f"voxel {ijk}: {float(value):g}{' ' + units if units else ''}"
    if st.labels is not None:
        c = int(st.labels.ids[ijk])
        if c:
            v = int(st.labels.values[c])
            entry = st.lut.entries.get(v)
            name = entry.name if entry is not None and entry.name else ""
            text += f", label {v}" + (f" {name}" if name else "")
        else:
            text += ", no object"
    return text
