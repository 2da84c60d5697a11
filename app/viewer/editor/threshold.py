"""The Threshold effect: the voxels in an intensity range become the chosen object (over
background only, unless "over other objects"), or the range becomes the brush's editable area
(Slicer's Threshold → Use for masking).  While the tool is chosen the slice views preview the
range: the in-range voxels of each slice are tinted in the object's colour.  Apply is one undo
step."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tagcast.errors import TagcastError
from tagcast.model import slices
from tagcast.model.state import ViewerState
from tagcast.segmentation.editing import threshold as threshold_op
from tagcast.viewer import disabled
from tagcast.viewer.actions import popup
from tagcast.viewer.editor import label_tools as lt
from tagcast.viewer.editor.state import EditorState, Tool, lut_row, previewing, set_brush
from tagcast.wording import count

PREVIEW_RGB = (255, 220, 0)     # the tint when no object is chosen
PREVIEW_ALPHA = 0.5


@dataclass
class ThresholdOptions:
    low: float | None = None     # None: not set yet (the window/level range is offered)
    high: float | None = None
    preview: bool = True
    overwrite: bool = False


def _options(state) -> ThresholdOptions:
    o = lt.options(state, Tool.THRESHOLD, ThresholdOptions)
    if o.low is None and state.volume is not None:
        o.low, o.high = state.level - state.window / 2, state.level + state.window / 2
    return o


def set_threshold(state: ViewerState, *, low=None, high=None, preview=None, overwrite=None) -> None:
    """The intensity range [low, high] (data units), the slice preview, and whether Apply may
    paint over other objects."""
    o = _options(state)
    lo = o.low if low is None else float(low)
    hi = o.high if high is None else float(high)
    if not (np.isfinite(lo) and np.isfinite(hi)) or lo > hi:
        raise TagcastError(f"threshold range {lo:g} … {hi:g}: expected finite low ≤ high")
    o.low, o.high = lo, hi
    if preview is not None:
        o.preview = bool(preview)
    if overwrite is not None:
        o.overwrite = bool(overwrite)


def apply_threshold(state: ViewerState, value):
    """The in-range voxels become object ``value`` (a new value makes the object): one step."""
    o = _options(state)
    if state.volume is None:
        raise TagcastError("open a volume first")
    if value is None:
        raise TagcastError("choose the object first (the Edit tab's object menu, or New object)")
    image = state.volume.data
    if image.ndim != 3:
        raise TagcastError("threshold needs a grey 3D volume")
    lo, hi, over = o.low, o.high, o.overwrite
    kept = [0]        # in-range voxels other objects keep (over other objects off): said

    def operation(ids, c):
        if not over:
            kept[0] = int((threshold_op(image, lo, hi) & (ids != 0) & (ids != c)).sum())
        return threshold_op(image, lo, hi, labels=ids, value=c, overwrite=over)

    edit = lt.apply(state, operation, f"threshold {lo:g} … {hi:g} into {lt.name(state, value)}",
                    new_value=value)
    if kept[0]:
        state.status += (f"; {count(kept[0], 'in-range voxel')} of other objects kept (tick "
                         "'over other objects' to take them)")
    return edit


def use_as_brush_range(state: ViewerState) -> None:
    """The range becomes the brush's intensity range (the editable area of paint and erase)."""
    o = _options(state)
    set_brush(state, intensity_range=(o.low, o.high))
    state.status = f"brush: only voxels in {o.low:g} … {o.high:g}"


def overlay_key(state: ViewerState) -> tuple:
    """What the slice preview depends on."""
    ed = state.editor
    if ed is None or ed.tool != Tool.THRESHOLD:
        return ()
    o = _options(state)
    return (o.low, o.high, o.preview, ed.value) if o.preview else ()


def decorate_slice(state: ViewerState, view: str, img: np.ndarray) -> np.ndarray:
    """Tint the in-range voxels of this slice (while the Threshold tool is chosen)."""
    if not overlay_key(state):
        return img
    o = _options(state)
    index = int(state.cursor[slices.fixed_axis(view)])
    grey = slices.extract(state.volume.data, view, index)
    inside = (grey >= o.low) & (grey <= o.high)
    if not inside.any():
        return img
    ed = state.editor
    rgb = (PREVIEW_RGB if ed.value is None else
           tuple(int(c * 255 + 0.5) for c in lut_row(state, ed.value).rgba[:3]))
    px = img[inside, :3].astype(np.float32)
    img[inside, :3] = (px * (1 - PREVIEW_ALPHA) + np.asarray(rgb, np.float32) * PREVIEW_ALPHA + 0.5
                       ).astype(np.uint8)
    return img


class ThresholdEffect(lt.LabelToolEffect):
    """Threshold: the range (with its preview in the slices), Apply, Use for the brush."""

    tool = Tool.THRESHOLD
    label = "Threshold"
    section = "threshold"

    def draw_options(self, ui, imgui, st: ViewerState, ed: EditorState) -> None:
        o = _options(st)
        vmin, vmax = st.volume.value_range()
        speed = max((vmax - vmin) / 500.0, 1e-3)
        imgui.set_next_item_width(200)
        changed, vals = imgui.drag_float2("range##threshold", [float(o.low), float(o.high)], speed,
                                          vmin, vmax, "%.0f")
        ui._rect(imgui, "edit:threshold_range")
        if changed and vals[0] <= vals[1]:
            popup.report(st, set_threshold, low=vals[0], high=vals[1])
        changed, v = imgui.checkbox("preview in the slices (Threshold tool)", o.preview)
        ui._rect(imgui, "edit:threshold_preview")
        if changed:
            popup.report(st, set_threshold, preview=v)
        changed, v = imgui.checkbox("over other objects##threshold", o.overwrite)
        ui._rect(imgui, "edit:threshold_overwrite")
        if changed:
            popup.report(st, set_threshold, overwrite=v)
        if imgui.button("Use as the brush's range"):
            popup.report(st, use_as_brush_range)
        ui._rect(imgui, "edit:threshold_brush")
        imgui.same_line()
        # (a new object is made by New object first: the Threshold fills the chosen one)
        why = disabled.first(disabled.PREVIEW if previewing(st) else None,
                             None if ed.value is not None else
                             "choose the object first: the 'object' menu at the top, or New object")
        disabled.begin(imgui, why)
        if imgui.button("Apply to the object##threshold"):
            popup.report(st, apply_threshold, ed.value)
        ui._rect(imgui, "edit:threshold_apply")
        disabled.end(imgui, ui.panel, why, "edit:threshold_apply", line=True)
        self.draw_job(ui, imgui, st)
