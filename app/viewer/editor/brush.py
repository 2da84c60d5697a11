"""Brush strokes, shared by the paint, erase and seeds effects.

A press begins a stroke (:meth:`BrushEffect.begin`: the effect's checks and a
:class:`~tagcast.viewer.editor.history.PendingEdit` of its layer), each dab paints a disc in
the slice's plane (or a sphere in the 3D view; radius in mm) and the segment from the previous
dab is filled so fast drags leave no gaps; the release commits the stroke as one undo step.
"""

from __future__ import annotations

from typing import ClassVar

from tagcast.model import label_edits as le
from tagcast.model.state import Edit, ViewerState
from tagcast.viewer.editor.effect import Effect
from tagcast.viewer.editor.history import PendingEdit
from tagcast.viewer.editor.state import EditorState, Stroke, editor


class BrushEffect(Effect):
    """An effect whose drag is a brush stroke on ``layer`` (``"labels"`` or ``"seeds"``)."""

    brush = True
    layer: ClassVar[str] = "labels"

    def begin(self, state: ViewerState) -> None:
        """A mouse press: the dabs until :meth:`release` are one undo step."""
        ed = editor(state)
        pending = self.start_stroke(state, ed)
        ed.stroke = Stroke(pending)

    def start_stroke(self, state: ViewerState, ed: EditorState) -> PendingEdit:
        """The effect's checks before a stroke and its pending undo step (raise to refuse)."""
        return PendingEdit(state, self.layer)

    def dab(self, state: ViewerState, ijk, *, plane_axis: int | None = None) -> None:
        """One brush dab at voxel ``ijk`` (a disc in the plane of ``plane_axis``, else a sphere);
        the segment from the previous dab of the stroke is filled."""
        ed = editor(state)
        if ed.stroke is None:
            self.begin(state)
        stroke = ed.stroke
        points = [tuple(ijk)] if stroke.last is None else le.stroke_points(stroke.last, ijk)[1:]
        stroke.last = tuple(int(v) for v in ijk)
        spacing = state.volume.spacing
        for p in points:
            brush = le.brush_mask(state.volume.data.shape[:3], p, radius_mm=ed.radius_mm,
                                  spacing=spacing, plane_axis=plane_axis)
            self.paint_dab(state, ed, brush, stroke.pending)

    def paint_dab(self, state: ViewerState, ed: EditorState, brush: le.BrushMask,
                  pending: PendingEdit) -> None:
        """Apply one dab's mask to the layer, recording the change in ``pending``."""
        raise NotImplementedError

    # ---- the mouse -----------------------------------------------------------------------------
    def press(self, state: ViewerState, ijk, *, plane_axis: int | None) -> None:
        if ijk is None:
            return
        self.begin(state)
        self.dab(state, ijk, plane_axis=plane_axis)

    def move(self, state: ViewerState, ijk, *, plane_axis: int | None) -> None:
        if editor(state).stroke is not None and ijk is not None:
            self.dab(state, ijk, plane_axis=plane_axis)

    def release(self, state: ViewerState) -> Edit | None:
        """The stroke becomes one undo step (named after the tool)."""
        ed = editor(state)
        if ed.stroke is None:
            return None
        pending = ed.stroke.pending
        ed.stroke = None
        return pending.commit(self.tool.value)
