"""The Segment editor's tools: the :class:`~tagcast.viewer.editor.state.Tool` → effect table,
and what the views, the keys and undo call on the active effect.

:data:`EFFECTS` lists every effect in the order of the Edit tab (its radio buttons and its
option sections).  Nothing outside this module compares the tool: callers ask
:func:`current` for the active effect and use its attributes and methods.
"""

from __future__ import annotations

from tagcast.errors import TagcastError
from tagcast.model.state import Edit, ViewerState
from tagcast.viewer.editor import grow_preview, label_tools, scissors, seeds, threshold
from tagcast.viewer.editor.brush import BrushEffect
from tagcast.viewer.editor.effect import Effect
from tagcast.viewer.editor.fill_between import FillBetweenEffect
from tagcast.viewer.editor.hollow import HollowEffect
from tagcast.viewer.editor.history import LayerSides, RegionSide, restore_region
from tagcast.viewer.editor.islands import IslandsEffect
from tagcast.viewer.editor.logical import LogicalEffect
from tagcast.viewer.editor.margin import MarginEffect
from tagcast.viewer.editor.paint import EraseEffect, PaintEffect
from tagcast.viewer.editor.scissors import ScissorsEffect
from tagcast.viewer.editor.seeds import SeedsEffect
from tagcast.viewer.editor.smoothing import SmoothingEffect
from tagcast.viewer.editor.state import Tool, editor, scale_radius
from tagcast.viewer.editor.statistics import StatisticsEffect
from tagcast.viewer.editor.threshold import ThresholdEffect
from tagcast.viewer.fine_levels import check_editable


class NavigateEffect(Effect):
    """No editing: the left button orbits the camera as without the editor."""

    tool = Tool.NAVIGATE
    label = "Navigate"
    key = "n"
    takes_mouse = False


EFFECTS: dict[Tool, Effect] = {e.tool: e for e in (
    NavigateEffect(), PaintEffect(), EraseEffect(), SeedsEffect(), IslandsEffect(),
    ScissorsEffect(), ThresholdEffect(), FillBetweenEffect(), SmoothingEffect(), MarginEffect(),
    HollowEffect(), LogicalEffect(), StatisticsEffect())}
KEYS = {e.key: e.tool for e in EFFECTS.values() if e.key}


def current(state: ViewerState) -> Effect:
    """The effect of the chosen tool."""
    return EFFECTS[editor(state).tool]


def overlay_key(state: ViewerState) -> tuple:
    """What the editor draws into the slice pictures depends on (part of their texture key):
    the seeds, the Threshold preview, the Scissors outline being drawn."""
    return (seeds.overlay_key(state), threshold.overlay_key(state), scissors.overlay_key(state))


def decorate_slice(state: ViewerState, view: str, img):
    """Draw the seeds, the Threshold preview and the Scissors outline into a slice picture."""
    img = seeds.decorate_slice(state, view, img)
    img = threshold.decorate_slice(state, view, img)
    return scissors.decorate_slice(state, view, img)


def sections(state: ViewerState | None = None) -> list[Effect]:
    """The effects that draw an options section, one per section title, in table order; an
    effect with ``options_when_chosen`` (the label tools) only while it is the chosen tool, as
    Slicer shows the active effect's options — the tab stays short."""
    chosen = state.editor.tool if state is not None and state.editor is not None else None
    seen, out = set(), []
    for e in EFFECTS.values():
        if getattr(e, "options_when_chosen", False) and e.tool != chosen:
            continue
        if e.section and e.section not in seen:
            seen.add(e.section)
            out.append(e)
    return out


def set_tool(state: ViewerState, tool) -> None:
    """Choose what a left click/drag in the views does (``navigate`` gives it back to the camera)."""
    try:
        tool = Tool(tool)
    except ValueError:
        raise TagcastError(f"unknown editor tool {tool!r}; use one of "
                           f"{', '.join(t.value for t in Tool)}") from None
    ed = editor(state)
    ed.tool = tool
    EFFECTS[tool].chosen(state, ed)


def takes_mouse(state: ViewerState) -> bool:
    """Whether a left click/drag in the views goes to the editor (a tool other than navigate)."""
    return (state.editor is not None and state.volume is not None
            and EFFECTS[state.editor.tool].takes_mouse)


# ---- the mouse, through the active effect ---------------------------------------------------------
def press(state: ViewerState, ijk, *, plane_axis: int | None) -> None:
    """Mouse press at voxel ``ijk`` with the active tool (islands: one click; brushes: a stroke);
    refused in a brick-cache scene, whose labels are a coarse level (:func:`~tagcast.viewer.
    fine_levels.edit_refusal`)."""
    if ijk is not None:
        check_editable(state)
        current(state).press(state, ijk, plane_axis=plane_axis)


def move(state: ViewerState, ijk, *, plane_axis: int | None) -> None:
    """Mouse moved with the button held."""
    current(state).move(state, ijk, plane_axis=plane_axis)


def end_stroke(state: ViewerState) -> Edit | None:
    """Mouse released: the stroke becomes one undo step."""
    return current(state).release(state)


def begin_stroke(state: ViewerState) -> None:
    """Begin a brush stroke with the active tool (nothing for a tool without a brush)."""
    eff = current(state)
    if isinstance(eff, BrushEffect):
        eff.begin(state)


def paint_stroke(state: ViewerState, points, *, plane_axis: int | None = None) -> Edit | None:
    """A whole stroke through voxel ``points`` (what a drag does), one undo step."""
    eff = current(state)
    if not isinstance(eff, BrushEffect):
        return None
    eff.begin(state)
    for p in points:
        eff.dab(state, p, plane_axis=plane_axis)
    return eff.release(state)


# ---- keys, every frame, undo ------------------------------------------------------------------
def key(state: ViewerState, name: str) -> bool:
    """The editor's shortcuts: B paint, E erase, G seeds, N navigate, [ and ] brush size."""
    if name in KEYS:
        set_tool(state, KEYS[name])
        state.status = f"edit tool: {KEYS[name].value}"
        return True
    if name in ("[", "]"):
        scale_radius(state, 1 / 1.25 if name == "[" else 1.25)
        return True
    return False


def poll(state: ViewerState, *, grower_factory=None) -> None:
    """Every frame: each effect applies what finished in the background."""
    if state.editor is None:
        return
    for eff in EFFECTS.values():
        eff.poll(state, grower_factory=grower_factory)


def busy(state: ViewerState) -> bool:
    """Whether a grow, an islands or a label-tool job runs (the window keeps drawing to show
    progress)."""
    ed = state.editor
    return ed is not None and ((ed.job is not None and ed.job.running)
                               or ed.islands_job is not None or label_tools.running(state))


def restore(state: ViewerState, side: RegionSide | LayerSides) -> None:
    """Undo/redo of a region edit: an undo of labels ends a grow preview first."""
    if isinstance(side, LayerSides):      # a step over both layers: each put back
        for one in side.sides:
            restore(state, one)
        return
    if side.layer != "seeds":
        grow_preview.discard(state, quiet=True)
    restore_region(state, side)
