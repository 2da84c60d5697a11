"""The Smoothing effect: median, opening, closing, Gaussian on the chosen object (or on each
object), or joint smoothing of all objects at once (no gaps or overlaps between them, as
Slicer's joint smoothing).  The size in mm: the kernel's diameter for median / opening /
closing, the Gaussian's sigma for Gaussian and joint — the field is labelled by which
(:func:`size_label`).  One undo step."""

from __future__ import annotations

import math
from dataclasses import dataclass

from tagcast.errors import TagcastError
from tagcast.model.state import ViewerState
from tagcast.segmentation.editing import SMOOTH_METHODS
from tagcast.segmentation.editing import smooth as smooth_op
from tagcast.viewer.editor import label_tools as lt
from tagcast.viewer import disabled
from tagcast.viewer.editor import rows
from tagcast.viewer.editor.state import EditorState, Tool, checked_choice, checked_mm

METHOD_LABELS = {"median": "median (spikes and notches)", "opening": "opening (thin parts off)",
                 "closing": "closing (gaps and holes filled)", "gaussian": "Gaussian",
                 "joint": "joint (all objects together)"}


@dataclass
class SmoothOptions:
    method: str = "median"
    mm: float | None = None          # None: the grid's default (default_kernel_mm)


DEFAULT_MM = 3.0


def _spacing(state: ViewerState):
    return state.labels.spacing if state.labels is not None else (
        state.volume.spacing if state.volume is not None else None)


def default_kernel_mm(state: ViewerState, method: str = "median") -> float:
    """The kernel a user gets before typing one: 3 mm, or for a median / opening / closing on
    coarse voxels the least that is two voxels across (6 mm on 3 mm voxels: a 3 mm kernel is one
    voxel there and changes nothing)."""
    spacing = _spacing(state)
    if spacing is None or method not in ELLIPSOID_METHODS:
        return DEFAULT_MM
    return max(DEFAULT_MM, 2.0 * min(float(s) for s in spacing))


def kernel_mm(state: ViewerState) -> float:
    """The kernel size in mm the Apply uses: the one set, else the grid's default."""
    o = lt.options(state, Tool.SMOOTHING, SmoothOptions)
    return o.mm if o.mm is not None else default_kernel_mm(state, o.method)


def set_smoothing(state: ViewerState, *, method=None, mm=None) -> None:
    """The method (median, opening, closing, gaussian, joint) and the kernel size in mm
    (the diameter; the Gaussian's σ for gaussian and joint)."""
    o = lt.options(state, Tool.SMOOTHING, SmoothOptions)
    if method is not None:
        o.method = checked_choice(method, SMOOTH_METHODS, "smoothing method")
    if mm is not None:
        o.mm = checked_mm(mm, "kernel size", most=200.0)


#: the methods whose kernel is an ellipsoid of voxels (the others' is the Gaussian's sigma)
ELLIPSOID_METHODS = ("median", "opening", "closing")


def size_label(method: str) -> str:
    """The size field's label for ``method``: what its millimetres are (the ImGui ID after
    ``###`` stays one, so the field keeps focus when the method changes)."""
    shown = "kernel (mm)" if method in ELLIPSOID_METHODS else "sigma (mm)"
    return f"{shown}###smooth_mm"


SIZE_TIPS = {True: "the kernel's diameter: an ellipsoid this many mm across",
             False: "the Gaussian's sigma (standard deviation) in mm"}


def kernel_voxels(mm: float, spacing) -> tuple[int, ...]:
    """Voxels across the median / opening / closing kernel along each axis: the ellipsoid
    ``mm`` across holds 2 * floor(mm / 2 / spacing) + 1 (so 3 mm on 3 mm voxels is 1 voxel)."""
    return tuple(2 * int(math.floor(mm / 2.0 / s + 1e-9)) + 1 for s in spacing)


def kernel_note(state: ViewerState) -> tuple[str, bool]:
    """(what the kernel is in voxels on this volume, whether it can change anything)."""
    o = lt.options(state, Tool.SMOOTHING, SmoothOptions)
    spacing = _spacing(state)
    if spacing is None:
        return "", True
    mm = kernel_mm(state)
    if o.method not in ELLIPSOID_METHODS:
        sig = ", ".join(f"{mm / s:.2g}" for s in spacing)
        return f"sigma {sig} voxels", True
    across = kernel_voxels(mm, spacing)
    if max(across) > 1:
        return "kernel " + "x".join(map(str, across)) + " voxels", True
    least = 2.0 * min(float(s) for s in spacing)
    return (f"a {mm:g} mm kernel is 1 voxel here (under two voxels across): it changes "
            f"nothing; use {least:g} mm or more"), False


def smooth_object(state: ViewerState, value=None):
    """Smooth object ``value`` with the set method (joint: every object; ``value`` unused).
    A median / opening / closing kernel of one voxel is refused (it would change nothing)."""
    o = lt.options(state, Tool.SMOOTHING, SmoothOptions)
    lab = state.labels
    if lab is None:
        raise TagcastError("no labels to smooth")
    note, works = kernel_note(state)
    if not works:
        raise TagcastError(f"{o.method} smoothing: {note}")
    target = None if o.method == "joint" else lt.object_id(state, value)
    spacing = lab.spacing
    mm = kernel_mm(state)
    what = (f"joint smoothing ({mm:g} mm)" if target is None else
            f"{o.method} smoothing of {lt.name(state, value)} ({mm:g} mm)")
    return lt.apply(state, lambda ids, _: smooth_op(ids, target, method=o.method, mm=mm,
                                                    spacing=spacing), what)


class SmoothingEffect(lt.LabelToolEffect):
    """Smoothing: method, kernel size, Apply."""

    tool = Tool.SMOOTHING
    label = "Smooth"
    section = "smoothing"

    def draw_options(self, ui, imgui, st: ViewerState, ed: EditorState) -> None:
        o = lt.options(st, self.tool, SmoothOptions)
        rows.choice(ui, imgui, st, "method##smooth", SMOOTH_METHODS, o.method,
                    [METHOD_LABELS[m] for m in SMOOTH_METHODS], "edit:smooth_method",
                    set_smoothing, "method", width=220)
        rows.millimetres(ui, imgui, st, size_label(o.method), kernel_mm(st), "edit:smooth_mm",
                         set_smoothing, "mm")
        if imgui.is_item_hovered():
            imgui.set_tooltip(SIZE_TIPS[o.method in ELLIPSOID_METHODS])
        imgui.same_line()
        note, works = kernel_note(st)     # what the mm are in voxels (as Slicer shows it)
        why = (None if o.method == "joint" and st.labels is not None else
               disabled.object_missing(st, ed, or_else="or choose joint smoothing (every object)"))
        # a kernel that would change nothing greys Apply out, saying so beside it (as Margin and
        # Hollow do for their sizes)
        why = disabled.first(None if works else note, why)
        rows.apply_button(ui, imgui, st, "Apply##smooth", "edit:smooth", why, smooth_object,
                          ed.value)
        imgui.text_disabled(note if works and note else " ")
        ui._rect(imgui, "edit:smooth_kernel")
        self.draw_job(ui, imgui, st)
