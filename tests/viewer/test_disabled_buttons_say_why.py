"""A greyed-out button says why, and what to do: the reason shows as a tooltip when the mouse is
over the button, and beside the main button of a section as a line.  Before, every Apply of the
Edit tab greyed out silently (no object chosen, no modifier, no grow preview, a preview on
show) and the user could only guess."""

import os
import pathlib

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import pytest
from tagcast.viewer.editor import logical, tools
from tagcast.viewer.editor import state as es

from tests.viewer.test_edit_label_tools import tall_ui  # noqa: F401

LABEL_TOOLS = [("hollow", "edit:hollow"), ("margin", "edit:margin_shrink"),
               ("smoothing", "edit:smooth"), ("logical", "edit:logical"),
               ("fill_between", "edit:fill"), ("threshold", "edit:threshold_apply")]


def _hover(ui, name):
    """The mouse over the recorded widget ``name``; returns the tooltip's reason shown."""
    ui.frame()
    x0, y0, x1, y1 = ui.frame_ui.panel.rects[name]
    ui.mouse((x0 + x1) / 2, (y0 + y1) / 2)
    ui.frame()
    ui.frame()
    return ui.frame_ui.panel.why_shown


@pytest.mark.parametrize("tool, button", LABEL_TOOLS)
def test_each_label_tools_apply_says_to_choose_the_object(tall_ui, tool, button):  # noqa: F811
    ui = tall_ui
    panel = ui.frame_ui.panel
    tools.set_tool(ui.state, tool)
    logical.set_logical(ui.state, modifier=7)         # (Logical's other need, met)
    assert es.editor(ui.state).value is None          # no object chosen yet
    ui.frame()
    why = panel.disabled[button]
    assert why and "choose the object first" in why and "'object' menu" in why
    assert why.startswith(panel.disabled_lines[button].rstrip(".")[:20])   # the line beside it
    assert _hover(ui, button) == why                                   # and the tooltip
    es.set_value(ui.state, 3)
    ui.frame()
    assert panel.disabled[button] is None and button not in panel.disabled_lines


def test_logical_without_a_modifier_says_to_choose_it(tall_ui):  # noqa: F811
    ui = tall_ui
    tools.set_tool(ui.state, "logical")
    es.set_value(ui.state, 3)
    logical.set_logical(ui.state, op="add", modifier=None)
    ui.frame()
    assert "modifier" in ui.frame_ui.panel.disabled["edit:logical"]
    logical.set_logical(ui.state, op="invert")                 # needs no modifier
    ui.frame()
    assert ui.frame_ui.panel.disabled["edit:logical"] is None


def test_accept_without_a_preview_says_to_grow_first_and_clear_seeds_says_there_are_none(tall_ui):  # noqa: F811
    ui = tall_ui
    ui.frame()
    panel = ui.frame_ui.panel
    assert "Grow" in panel.disabled["edit:accept"] and "seeds" in panel.disabled["edit:accept"]
    assert panel.disabled_lines["edit:accept"]                 # said on the row, not only on hover
    assert _hover(ui, "edit:accept") == panel.disabled["edit:accept"]
    assert _hover(ui, "edit:clear_seeds").startswith("no seeds to clear")
    assert panel.disabled["edit:cancel"] == "no grow is running"


def test_merge_selected_says_how_to_select(tall_ui):  # noqa: F811
    ui = tall_ui
    ui.frame()
    why = ui.frame_ui.panel.disabled["edit:merge"]
    assert "select two or more objects" in why and "Ctrl+click" in why
    ui.state.selection = {3, 7}
    ui.frame()
    assert ui.frame_ui.panel.disabled["edit:merge"] is None


def test_the_slices_tabs_object_statistics_says_select_an_object(make_ui):
    ui = make_ui((900, 700), tab="Slices")
    ui.state.selection = set()
    ui.frame()
    panel = ui.frame_ui.panel
    assert panel.disabled["object_stats"].startswith("select an object first")
    assert _hover(ui, "object_stats").startswith("select an object first")


def test_no_button_is_greyed_out_without_the_helper():
    """Every greyed-out widget of the panel goes through tagcast.viewer.disabled (which needs a
    reason); a bare imgui.begin_disabled would grey one out silently again."""
    root = pathlib.Path(__file__).resolve().parents[2] / "app" / "viewer"
    bare = [f"{p.relative_to(root)}:{n}" for p in root.rglob("*.py") if p.name != "disabled.py"
            for n, line in enumerate(p.read_text().splitlines(), 1)
            if "imgui.begin_disabled(" in line and "scissors.py" not in str(p)]
    assert not bare, bare          # (Scissors greys a hint text under a preview, no button)
