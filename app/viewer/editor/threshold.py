"""The Threshold effect: the voxels in an intensity range become the chosen object (over
background only, unless "over other objects"), or the range becomes the brush's editable area
(Slicer's Threshold → Use for masking).  While the tool is chosen the slice views preview the
range: the in-range voxels of each slice are tinted and outlined (:func:`preview_colours`), in
the object's colour where that stands out from the pixel under it and in black or white (the
one farther from the object's colour) where it does not — a tint in the object's colour alone
could not be seen over that object, or over anything drawn in its colour (note10).  Apply is
one undo step."""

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


def counter_colour(rgb) -> np.ndarray:
    """Black or white (0..255), whichever has the larger WCAG contrast with ``rgb`` (0..255):
    at least 4.58:1 for any colour."""
    from tagcast.model.distinct_colour import contrast_ratio

    c = np.asarray(rgb, float)[:3] / 255.0
    white = contrast_ratio(c, np.ones(3)) >= contrast_ratio(c, np.zeros(3))
    return np.full(3, 255.0 if white else 0.0)


def preview_colours(px: np.ndarray, rgb) -> np.ndarray:
    """Per pixel under the preview (``px``: (N, 3) 0..255), the colour it is drawn towards: the
    object's ``rgb``, except where the pixel lies within half the distance (RGB) between that
    and its :func:`counter_colour` — over the object, or anything drawn in its colour — where
    it is the counter colour.  Either way the pixel is at least half that distance from the
    colour it is drawn towards (the triangle inequality), so a tint of alpha moves it by at
    least alpha / 2 of it, whatever lies under it."""
    ink, counter = np.asarray(rgb, np.float32)[:3], counter_colour(rgb).astype(np.float32)
    px = np.asarray(px, np.float32)
    half = float(np.linalg.norm(ink - counter)) / 2
    near = np.sqrt(((px - ink) ** 2).sum(-1)) < half
    return np.where(near[:, None], counter, ink)


def _edge(inside: np.ndarray) -> np.ndarray:
    """The in-range pixels with a 4-neighbour out of range (the slice's own border is not an
    edge: the range goes on past the picture)."""
    pad = np.pad(inside, 1, mode="edge")
    interior = pad[:-2, 1:-1] & pad[2:, 1:-1] & pad[1:-1, :-2] & pad[1:-1, 2:]
    return inside & ~interior


def decorate_slice(state: ViewerState, view: str, img: np.ndarray) -> np.ndarray:
    """Tint the in-range voxels of this slice and outline them, each pixel towards the colour
    of :func:`preview_colours` (while the Threshold tool is chosen)."""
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
    edge = _edge(inside)
    outline = preview_colours(img[edge, :3], rgb).astype(np.uint8)   # of what lies under it
    px = img[inside, :3].astype(np.float32)
    ink = preview_colours(px, rgb)
    img[inside, :3] = (px * (1 - PREVIEW_ALPHA) + ink * PREVIEW_ALPHA + 0.5).astype(np.uint8)
    img[edge, :3] = outline      # full strength, so the range's border reads at any tint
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
