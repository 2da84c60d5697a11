"""Edit tab → New object with a chosen class: under a colour table with names (`--lut
totalseg`), typing a class name ("liver", "kidney left") or a value ("5", "5 tumour") in the
field beside New object gives the new object that value (when it is free) — before, New object
always took the next free class and a rename kept the value, only saying the name was taken.
One undo step; a value another object holds is refused in the error popup."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import pytest
from tagcast.errors import TagcastError
from tagcast.model.lut_files import preset_lut
from tagcast.viewer.actions import scene
from tagcast.viewer.actions import undo as undo_actions
from tagcast.viewer.editor import objects

from tests.viewer.test_new_object_with_a_preset_table import ct, organs  # noqa: F401
from tests.viewer.test_seeds_on_accepted_objects import state  # noqa: F401


@pytest.mark.parametrize("text,value,name", [
    ("liver", 5, "liver"), ("Kidney Left", 3, "kidney_left"), ("5", 5, "liver"),
    ("5: tumour", 5, "tumour"), ("200 cyst", 200, "cyst"), ("", 1, "spleen"),
])
def test_the_field_picks_the_class(ct, text, value, name):  # noqa: F811
    table = preset_lut("totalseg")
    assert objects.create_object_from_text(ct, text) == value
    assert ct.object_values() == [value] and ct.entry(value).name == name
    assert ct.editor.value == value and ct.editor.seed_value == value
    if value in table.entries:
        assert ct.entry(value).rgba == table.entries[value].rgba      # the class's colour
    assert ct.status == f"created object {value}: {name}"
    undo_actions.undo(ct)                                              # one step
    assert ct.object_values() == []


def test_a_value_another_object_holds_is_refused(organs):  # noqa: F811
    with pytest.raises(TagcastError, match="value 5 is already object 5 'liver'"):
        objects.create_object_from_text(organs, "5")
    assert organs.object_values() == [1, 5]
    # a class name another object carries: a fresh value above the table, and said
    v = objects.create_object_from_text(organs, "liver")
    assert v == 118 and "object 5 is also named 'liver'" in organs.status


def test_a_deleted_objects_value_can_be_chosen_again(organs):  # noqa: F811
    objects.delete_object(organs, 5)
    assert objects.create_object_from_text(organs, "liver") == 5
    assert organs.object_values() == [1, 5] and organs.entry(5).name == "liver"


def test_the_edit_tab_field_and_button(gl_ctx, state, tmp_path, monkeypatch):  # noqa: F811
    from tagcast.viewer.headless_ui import HeadlessUI

    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    scene.load_scene(state, state.volume, None, preset_lut("totalseg"))
    ui = HeadlessUI(state, (1100, 720), ctx=gl_ctx)
    try:
        ui.frame_ui.panel.tab = "Edit"
        ui.frame()
        ui.click_widget("edit:new_name")
        ui.frame()
        ui.type_text("pancreas")
        ui.frame()
        ui.click_widget("edit:new")
        ui.frame()
        assert state.status == "created object 7: pancreas" and state.object_values() == [7]
        assert state.editor.value == 7
        ui.click_widget("edit:new")          # the field was cleared: the next free class
        ui.frame()
        assert state.status == "created object 1: spleen" and state.object_values() == [1, 7]
        ui.click_widget("edit:new_name")
        ui.frame()
        ui.type_text("7")
        ui.frame()
        ui.click_widget("edit:new")
        ui.frame()
        assert state.error is not None and "value 7 is already object 7 'pancreas'" in state.error
        assert state.object_values() == [1, 7]
        # the refused "7" stays in the field; a click selects it, so typing replaces it
        ui.frame()
        ui.click_widget("error_ok")          # the user dismisses the refusal
        ui.frame()
        assert state.error is None
        ui.click_widget("edit:new_name")
        ui.frame()
        ui.type_text("3")
        ui.frame()
        ui.click_widget("edit:new")
        ui.frame()
        assert state.error is None, state.error
        assert state.object_values() == [1, 3, 7], state.status
    finally:
        ui.release()


def test_a_rename_to_a_free_class_points_at_the_field(ct):  # noqa: F811
    from tagcast.viewer.actions import lut

    v = objects.create_object(ct, "cyst")
    lut.rename(ct, v, "liver", merge=False)
    assert ct.status.endswith("for an object of value 5, type 'liver' beside New object)")
