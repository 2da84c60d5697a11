"""After reopening a saved scene, or restoring an autosave, the Edit tab's *object* and *seeds
for* menus show the scene's objects with one of them chosen — as after New object, Grow and
Accept in the session that made them.  CT walk (docs/walk-ct-tools.md, 'Left as found'): both
menus started empty after a reopen or a Restore, and the first seed stroke was refused."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.viewer import autosave
from tagcast.viewer.actions import scene_file as scene_actions
from tagcast.viewer.editor import grow_preview, objects, seeds, tools
from tagcast.viewer.editor import state as es

from tests.viewer.opening import open_file
from tests.viewer.imgui_calls import calls_in_one_frame
from tests.viewer.test_scene_file_tab import _scene_on_file
from tests.waiting import HANG_S

SIZE = (1100, 900)


def _menus(ui, monkeypatch):
    """What the Edit tab's two menus show in one frame: {label: (shown item, items)}."""
    shown = {}
    for label, current, items, *_ in calls_in_one_frame(ui, monkeypatch, "combo"):
        if label in ("object", "seeds for"):
            shown[label] = (items[current] if 0 <= current < len(items) else "", list(items))
    return shown


def grow_two_objects(st):
    """New object 'left' and 'right', a stroke each and a background one, Grow, Accept."""
    for name, at in (("left", (8, 8, 8)), ("right", (22, 19, 15))):
        _seed(st, objects.create_object(st, name), at)
    _seed(st, es.BACKGROUND_SEED, (2, 26, 2))
    job = grow_preview.start(st)
    assert job.wait(HANG_S), "grow did not finish"
    assert grow_preview.poll(st), job.error
    assert grow_preview.accept(st)


def _seed(st, value, ijk):
    tools.set_tool(st, "seeds")
    seeds.set_seed_value(st, value)
    tools.paint_stroke(st, [ijk], plane_axis=2)


@pytest.fixture
def live(make_ui, tmp_path):
    """Two objects made in the Edit tab from seeds (New object, strokes, Grow, Accept), with
    background seeds; the scene saved."""
    vol = _scene_on_file(tmp_path)[0]          # the image only: the objects are grown here
    ui = make_ui(SIZE, scene=(vol, None, None), tab="Edit")
    st = ui.state
    grow_two_objects(st)
    tools.set_tool(st, "navigate")
    scene_actions.save_scene(st, str(tmp_path / "two"))
    return ui


def _expected(st):
    names = [f"{v}: {st.entry(v).name}" for v in st.object_values()]
    return names, ["Background"] + names


def _check(menus, names, seed_items):
    obj_shown, obj_items = menus["object"]
    seed_shown, seed_items_seen = menus["seeds for"]
    assert obj_items == names
    assert seed_items_seen == seed_items
    assert obj_shown in names, f"object menu shows {obj_shown!r}"
    assert seed_shown in seed_items, f"seeds for shows {seed_shown!r}"


def test_the_menus_after_a_fresh_grow_and_accept(live, monkeypatch):
    names, seed_items = _expected(live.state)
    assert len(names) == 2
    _check(_menus(live, monkeypatch), names, seed_items)


def test_the_menus_after_reopening_the_saved_scene(live, make_ui, tmp_path, monkeypatch):
    names, seed_items = _expected(live.state)
    ui = make_ui(SIZE, tab="Edit")
    open_file(ui.state, tmp_path / "two.tagcast.json")
    ui.frame()
    assert ui.state.object_values() == live.state.object_values()
    assert np.count_nonzero(es.editor(ui.state).seeds) > 0
    _check(_menus(ui, monkeypatch), names, seed_items)
    # the first seed stroke takes (it was refused: 'choose the object the seeds are for')
    before = np.count_nonzero(es.editor(ui.state).seeds)
    tools.set_tool(ui.state, "seeds")
    tools.paint_stroke(ui.state, [(12, 12, 12)], plane_axis=2)
    assert ui.state.error is None and np.count_nonzero(es.editor(ui.state).seeds) > before


def test_the_menus_after_restoring_an_autosave(live, make_ui, monkeypatch):
    names, seed_items = _expected(live.state)
    autosave.Autosave().save_now(live.state)        # what a crashed viewer leaves behind
    ui = make_ui(SIZE, scene=(live.state.volume, None, None), tab="Edit")   # opened again
    assert "restore:restore" in ui.frame_ui.panel.rects
    ui.click_widget("restore:restore")
    ui.frame()
    assert ui.state.status.startswith("restored"), ui.state.status
    _check(_menus(ui, monkeypatch), names, seed_items)
