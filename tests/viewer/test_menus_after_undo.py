"""After **Ctrl+Z** of *create object* (or of a Grow that made the objects) the Edit tab's
*object* and *seeds for* menus name one of the objects that remain — they were empty (WALK4,
docs/walk-session7.md "Left as found": the editor kept the undone value; Paint then picked the
first object behind the user's back)."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

from tagcast.viewer.actions import undo
from tagcast.viewer.editor import objects

from tests.viewer.test_edit_menus_after_reopen import (SIZE, _check, _expected, _menus, _seed,
                                                       grow_two_objects)
from tests.viewer.test_scene_file_tab import _scene_on_file


def _edit_ui(make_ui, tmp_path):
    vol = _scene_on_file(tmp_path)[0]
    return make_ui(SIZE, scene=(vol, None, None), tab="Edit")


def test_undoing_create_object_leaves_the_other_object_named(make_ui, tmp_path, monkeypatch):
    ui = _edit_ui(make_ui, tmp_path)
    st = ui.state
    left = objects.create_object(st, "left")
    _seed(st, left, (8, 8, 8))
    objects.create_object(st, "right")
    assert undo.undo(st) and st.status.startswith("undo: create object")
    names, seed_items = _expected(st)
    assert names == [f"{left}: left"]
    _check(_menus(ui, monkeypatch), names, seed_items)
    assert _menus(ui, monkeypatch)["object"][0] == f"{left}: left"
    assert undo.redo(st)                         # redo: both listed, one of them chosen
    names, seed_items = _expected(st)
    assert len(names) == 2
    _check(_menus(ui, monkeypatch), names, seed_items)


def test_undoing_a_new_object_after_grow_and_accept_names_a_grown_one(make_ui, tmp_path,
                                                                     monkeypatch):
    ui = _edit_ui(make_ui, tmp_path)
    st = ui.state
    grow_two_objects(st)
    names_before = _expected(st)[0]
    third = objects.create_object(st, "third")
    assert undo.undo(st)                         # the third object's creation undone
    names, seed_items = _expected(st)
    assert names == names_before and f"{third}: third" not in names
    _check(_menus(ui, monkeypatch), names, seed_items)
