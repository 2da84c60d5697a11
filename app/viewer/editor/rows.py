"""The rows of the effects' options panels, drawn one way.

Each row is a labelled ImGui widget whose rectangle is recorded for the headless tests
(``ui._rect(imgui, name)``) and whose change goes through the effect's own setter by
:func:`tagcast.viewer.actions.popup.report` — the setter validates (a bad value becomes the
error popup) and the option is named by keyword (``set_margin(state, mm=…)``).  An apply
button is greyed out until its effect can run and while a grow preview is on show, and says
why (:mod:`tagcast.viewer.disabled`).
"""

from __future__ import annotations

from tagcast.model.state import ViewerState
from tagcast.viewer import disabled
from tagcast.viewer.actions import popup
from tagcast.viewer.editor.state import previewing


def millimetres(ui, imgui, st: ViewerState, label: str, value: float, rect: str, setter,
                option: str, *, width: float = 120) -> None:
    """A millimetre field (steps of 0.5 mm, 2 mm with Ctrl) for ``setter(st, option=mm)``."""
    imgui.set_next_item_width(width)
    changed, mm = imgui.input_float(label, float(value), 0.5, 2.0, "%.1f")
    ui._rect(imgui, rect)
    if changed:
        popup.report(st, setter, **{option: mm})


def choice(ui, imgui, st: ViewerState, label: str, choices, current, names, rect: str, setter,
           option: str, *, width: float = 200) -> None:
    """A menu of ``choices`` shown as ``names`` (``current`` none of them: nothing shown) for
    ``setter(st, option=choice)``."""
    choices = list(choices)
    imgui.set_next_item_width(width)
    at = choices.index(current) if current in choices else -1
    menu_below(imgui)
    changed, i = imgui.combo(label, at, list(names))
    ui._rect(imgui, rect)
    if changed and 0 <= i < len(choices):
        popup.report(st, setter, **{option: choices[i]})


#: the fewest menu rows a menu shows below its row before it may open upwards instead
MENU_ROWS_BELOW = 3
#: at most this many rows at once (ImGui's own default height), then the menu scrolls
MENU_ROWS = 8


def menu_below(imgui) -> None:
    """Call before a combo: its menu opens downwards, inside the window.  ImGui opens a combo's
    menu upwards, over the rows above, when its 8 rows do not fit under it — near the panel's
    bottom (docs/walk-session9.md: the Logical modifier menu); here the menu is made as tall as
    the room under the row (it scrolls), unless that room holds under
    :data:`MENU_ROWS_BELOW` rows."""
    view = imgui.get_main_viewport()
    pad = imgui.get_style().display_safe_area_padding.y
    row_bottom = imgui.get_cursor_screen_pos().y + imgui.get_frame_height()
    room = view.work_pos.y + view.work_size.y - pad - row_bottom
    per_row = imgui.get_text_line_height_with_spacing()
    frame = 2 * imgui.get_style().window_padding.y
    if room >= MENU_ROWS_BELOW * per_row + frame:
        imgui.set_next_window_size_constraints(
            imgui.ImVec2(0, 0), imgui.ImVec2(float("inf"), min(room, MENU_ROWS * per_row + frame)))


def switch(ui, imgui, st: ViewerState, label: str, value: bool, rect: str, setter,
           option: str) -> None:
    """A checkbox for ``setter(st, option=on)``."""
    changed, on = imgui.checkbox(label, bool(value))
    ui._rect(imgui, rect)
    if changed:
        popup.report(st, setter, **{option: on})


def apply_button(ui, imgui, st: ViewerState, label: str, rect: str, why: str | None, action,
                 *args, line: bool = True) -> None:
    """A button running ``action(st, *args)``: greyed out while ``why`` gives a reason (None: it
    can run), and while a grow preview is on show (its labels are not the ones edited) — the
    reason shown on hover and, with ``line``, beside the button (:mod:`tagcast.viewer.disabled`)."""
    why = disabled.first(disabled.PREVIEW if previewing(st) else None, why)
    disabled.begin(imgui, why)
    if imgui.button(label):
        popup.report(st, action, *args)
    ui._rect(imgui, rect)
    disabled.end(imgui, ui.panel, why, rect, line=line)
