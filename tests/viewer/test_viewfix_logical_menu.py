"""The Logical section's menus open downwards, inside the window, below the row clicked — a
Slicer user reads a menu under its button.  Near the panel's bottom the modifier menu opened
upwards, over the rows above it (docs/walk-session9.md, 'Left as found')."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import pytest
from tagcast.viewer.editor import label_tools, logical, objects, tools
from tagcast.viewer.editor import state as es

MODIFIER = "edit:logical_modifier"


def _logical_ui(make_ui, height):
    """Twelve objects (a menu longer than the room under the row), the Logical tool."""
    ui = make_ui((900, height), tab="Edit")
    st = ui.state
    for i in range(10):
        objects.create_object(st, f"organ {i}")
    tools.set_tool(st, "logical")
    es.set_value(st, 3)
    logical.set_logical(st, op="add", modifier=7)
    ui.frame()
    ui.frame()
    return ui


def _open_menu(ui, rect):
    """Click the menu row ``rect``; (row, menu) rectangles as ImGui placed the menu's window."""
    x0, y0, x1, y1 = row = ui.frame_ui.panel.rects[rect]
    ui.click((x0 + x1) / 2, (y0 + y1) / 2)
    ui.frame()
    w = ui.imgui.internal.find_window_by_name("##Combo_00")
    assert w is not None and w.active, "no menu open"
    return row, (w.pos.x, w.pos.y, w.pos.x + w.size.x, w.pos.y + w.size.y)


@pytest.mark.parametrize("height", [800, 1000])
def test_the_modifier_menu_opens_below_its_row_inside_the_window(make_ui, height):
    ui = _logical_ui(make_ui, height)
    row, menu = _open_menu(ui, MODIFIER)
    assert row[3] < 0.9 * height          # the row sits in the panel's lower part
    assert menu[1] >= row[3] - 1, f"menu {menu} opens above its row {row}"
    assert menu[3] <= height, f"menu {menu} runs off the {height}-px window"


def test_an_item_of_the_shortened_menu_is_chosen_by_a_click(make_ui):
    ui = _logical_ui(make_ui, 800)
    _, (x0, y0, x1, _) = _open_menu(ui, MODIFIER)
    ui.click((x0 + x1) / 2, y0 + 12)        # the menu's first row
    ui.frame()
    others = [v for v in ui.state.object_values() if v != 3]
    opts = label_tools.options(ui.state, es.Tool.LOGICAL, logical.LogicalOptions)
    assert opts.modifier == others[0]
