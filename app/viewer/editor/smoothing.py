"""The Smoothing effect: median, opening, closing, Gaussian on the chosen object (or on each
object), or joint smoothing of all objects at once (no gaps or overlaps between them, as
Slicer's joint smoothing).  Kernel size in mm.  One undo step."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tagcast.errors import TagcastError
from tagcast.model.state import ViewerState
from tagcast.segmentation.editing import SMOOTH_METHODS
from tagcast.segmentation.editing import smooth as smooth_op
from tagcast.viewer.actions import popup
from tagcast.viewer.editor import label_tools as lt
from tagcast.viewer.editor.state import EditorState, Tool, previewing

METHOD_LABELS = {"median": "median (spikes and notches)", "opening": "opening (thin parts off)",
                 "closing": "closing (gaps and holes filled)", "gaussian": "Gaussian",
                 "joint": "joint (all objects together)"}


@dataclass
class SmoothOptions:
    method: str = "median"
    mm: float = 3.0


def set_smoothing(state: ViewerState, *, method=None, mm=None) -> None:
    """The method (median, opening, closing, gaussian, joint) and the kernel size in mm
    (the diameter; the Gaussian's σ for gaussian and joint)."""
    o = lt.options(state, Tool.SMOOTHING, SmoothOptions)
    if method is not None:
        if method not in SMOOTH_METHODS:
            raise TagcastError(f"smoothing method {method!r}: use one of {', '.join(SMOOTH_METHODS)}")
        o.method = method
    if mm is not None:
        d = float(mm)
        if not np.isfinite(d) or d <= 0 or d > 200:
            raise TagcastError(f"kernel size {mm!r} mm: expected a number above 0 and up to 200")
        o.mm = d


def smooth_object(state: ViewerState, value=None):
    """Smooth object ``value`` with the set method (joint: every object; ``value`` unused)."""
    o = lt.options(state, Tool.SMOOTHING, SmoothOptions)
    lab = state.labels
    if lab is None:
        raise TagcastError("no labels to smooth")
    target = None if o.method == "joint" else lt.object_id(state, value)
    spacing = lab.spacing
    what = (f"joint smoothing ({o.mm:g} mm)" if target is None else
            f"{o.method} smoothing of {lt.name(state, value)} ({o.mm:g} mm)")
    return lt.apply(state, lambda ids, _: smooth_op(ids, target, method=o.method, mm=o.mm,
                                                    spacing=spacing), what)


class SmoothingEffect(lt.LabelToolEffect):
    """Smoothing: method, kernel size, Apply."""

    tool = Tool.SMOOTHING
    label = "Smooth"
    section = "smoothing"

    def draw_options(self, ui, imgui, st: ViewerState, ed: EditorState) -> None:
        o = lt.options(st, self.tool, SmoothOptions)
        methods = list(SMOOTH_METHODS)
        imgui.set_next_item_width(220)
        changed, i = imgui.combo("method##smooth", methods.index(o.method),
                                 [METHOD_LABELS[m] for m in methods])
        ui._rect(imgui, "edit:smooth_method")
        if changed:
            popup.report(st, set_smoothing, method=methods[i])
        imgui.set_next_item_width(120)
        changed, mm = imgui.input_float("kernel (mm)", o.mm, 0.5, 2.0, "%.1f")
        ui._rect(imgui, "edit:smooth_mm")
        if changed:
            popup.report(st, set_smoothing, mm=mm)
        imgui.same_line()
        has = st.labels is not None and (o.method == "joint" or ed.value in st.object_values())
        imgui.begin_disabled(not has or previewing(st))
        if imgui.button("Apply##smooth"):
            popup.report(st, smooth_object, ed.value)
        ui._rect(imgui, "edit:smooth")
        imgui.end_disabled()
        self.draw_job(ui, imgui, st)
