"""The paint and erase effects: a brush of the chosen object (or 0) over the labels.

Slicer's editable-area rules (everywhere, only where empty, only over one object) and an
intensity range limit what a dab changes; the voxel work is :mod:`tagcast.model.label_edits`.
The brush options (radius, editable area, intensity range) are this module's panel section; the
seeds effect uses the same radius and range.
"""

from __future__ import annotations

from tagcast.errors import TagcastError
from tagcast.model import label_edits as le
from tagcast.model.labels import has_object
from tagcast.model.state import ViewerState
from tagcast.viewer.actions import popup
from tagcast.viewer.editor import rows, seed_follow
from tagcast.viewer.editor.brush import BrushEffect
from tagcast.viewer.editor.history import PendingEdit
from tagcast.viewer.editor.state import (
    EditorState,
    Tool,
    add_value,
    choose_listed_object,
    editor,
    ensure_labels,
    lut_row,
    previewing,
    set_brush,
)

RULE_LABELS = {"everywhere": "everywhere", "empty": "only where empty", "over": "only over object"}


class PaintEffect(BrushEffect):
    """Paint the brush's object (``ed.value``) where the editable-area rule allows."""

    tool = Tool.PAINT
    label = "Paint"
    key = "b"
    section = "brush"
    redraws_3d = True

    def chosen(self, state: ViewerState, ed: EditorState) -> None:
        """Paint or erase chosen with no object: the first object becomes the brush's."""
        if ed.value is None and state.labels is not None:
            choose_listed_object(state)   # through set_value: the seeds' target follows it too

    def start_stroke(self, state: ViewerState, ed: EditorState) -> PendingEdit:
        if previewing(state):
            raise TagcastError("accept or discard the grow preview before painting labels")
        ensure_labels(state)
        if self.tool is Tool.PAINT and ed.value is None:
            raise TagcastError("choose the object to paint (or create one) first")
        pending = PendingEdit(state, "labels")
        if self.tool is Tool.PAINT:
            add_value(state, ed.value)    # before the first dab: a rewrite of IDs happens once
            if ed.value not in state.lut.entries:
                pending.lut(ed.value, lut_row(state, ed.value))
        return pending

    def paint_value(self, state: ViewerState, ed: EditorState) -> int:
        """The compact ID a dab writes."""
        return state.labels.compact_of(ed.value)

    def paint_dab(self, state, ed, brush, pending) -> None:
        """Paint (the brush's object) or erase (0) under ``brush`` by the editable-area rule."""
        lab = state.labels
        over = None
        if ed.rule == "over":
            if ed.over is None or not has_object(lab, ed.over):
                return  # painting over an absent object changes nothing
            over = lab.compact_of(ed.over)
        pending.add(le.paint(lab.ids, brush, self.paint_value(state, ed), rule=ed.rule, over=over,
                             image=state.volume.data, intensity_range=ed.intensity_range))

    def brush_value(self, ed: EditorState) -> int | None:
        return ed.value

    def release(self, state: ViewerState):
        """The stroke becomes one undo step, with the seeds under it following the voxels it
        changed (:func:`~tagcast.viewer.editor.seed_follow.follow_voxels`: a background seed
        under a painted object goes, an erased object's seeds go)."""
        ed = editor(state)
        if ed.stroke is None:
            return None
        pending = ed.stroke.pending
        ed.stroke = None
        step = pending.edit(self.tool.value)       # the stroke's box, before and after
        if step is None:
            return None
        seeds = seed_follow.follow_voxels(state, step.after.box, step.before.block,
                                          step.after.block, before_values=step.before.values)
        return seed_follow.commit(state, [pending, seeds], self.tool.value)

    def draw_options(self, ui, imgui, st, ed) -> None:
        """Radius, editable area (and its object), intensity range."""
        imgui.set_next_item_width(200)
        changed, r = imgui.slider_float("radius (mm)", ed.radius_mm, 0.5, 50.0, "%.1f",
                                        imgui.SliderFlags_.logarithmic)
        ui._rect(imgui, "edit:radius")
        if changed:
            popup.report(st, set_brush, radius_mm=r)
        rows.choice(ui, imgui, st, "editable area", RULE_LABELS, ed.rule, RULE_LABELS.values(),
                    "edit:rule", set_brush, "rule")
        if ed.rule == "over" and st.labels is not None:
            values = st.object_values()
            rows.choice(ui, imgui, st, "over object", values, ed.over,
                        [f"{v}: {st.entry(v).name}" for v in values], "edit:over", set_brush, "over")
        on = ed.intensity_range is not None
        changed, on2 = imgui.checkbox("intensity range", on)
        ui._rect(imgui, "edit:range")
        lo_v, hi_v = st.volume.value_range()
        if changed:
            popup.report(st, set_brush,
                           intensity_range=((st.level - st.window / 2, st.level + st.window / 2)
                                            if on2 else None))
        if ed.intensity_range is not None:
            lo, hi = ed.intensity_range
            imgui.set_next_item_width(200)
            changed, (lo, hi) = _drag_range(imgui, lo, hi, lo_v, hi_v)
            ui._rect(imgui, "edit:range_values")
            if changed and lo <= hi:
                popup.report(st, set_brush, intensity_range=(lo, hi))


class EraseEffect(PaintEffect):
    """Erase (write 0) where the editable-area rule allows; shares the brush section."""

    tool = Tool.ERASE
    label = "Erase"
    key = "e"

    def paint_value(self, state, ed) -> int:
        return 0

    def brush_value(self, ed: EditorState) -> int | None:
        return None


def _drag_range(imgui, lo, hi, vmin, vmax):
    speed = max((vmax - vmin) / 500.0, 1e-3)
    changed, vals = imgui.drag_float2("low, high", [float(lo), float(hi)], speed, vmin, vmax, "%.0f")
    return changed, (float(vals[0]), float(vals[1]))
