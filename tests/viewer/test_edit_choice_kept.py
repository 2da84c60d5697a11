"""A saved scene and an autosave record the Edit tab's *object* and *seeds for* choices — the
object the user last worked on and the seeds' target — and reopening the scene or restoring the
autosave brings them back (they came back as the first object, seeds following it: not
recorded).  A scene or autosave written before the record opens as before: the first object."""

from __future__ import annotations

import json
import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import pytest
from tagcast.errors import TagcastError
from tagcast.scene_file import read_scene
from tagcast.viewer import autosave
from tagcast.viewer.actions import scene_file as scene_actions
from tagcast.viewer.editor import seeds
from tagcast.viewer.editor import state as es

from tests.viewer.opening import open_file
from tests.viewer.test_edit_menus_after_reopen import SIZE, _menus, live  # noqa: F401


def _names(st):
    return {v: f"{v}: {st.entry(v).name}" for v in st.object_values()}


def _choose(st, obj, target):
    """What the two menus do: the object painted, then the seeds' target."""
    es.set_value(st, obj)
    seeds.set_seed_value(st, target)


def _shown(ui, monkeypatch):
    menus = _menus(ui, monkeypatch)
    return menus["object"][0], menus["seeds for"][0]


def _manifest(path):
    return json.loads(path.read_text())


def _reopen(make_ui, path):
    ui = make_ui(SIZE, tab="Edit")
    open_file(ui.state, path)
    ui.frame()
    return ui


def _restore(make_ui, live):
    ui = make_ui(SIZE, scene=(live.state.volume, None, None), tab="Edit")   # opened again
    assert "restore:restore" in ui.frame_ui.panel.rects
    ui.click_widget("restore:restore")
    ui.frame()
    assert ui.state.status.startswith("restored"), ui.state.status
    return ui


@pytest.mark.parametrize("target", ["background", "first"])
def test_reopening_a_scene_brings_back_the_object_last_worked_on(live, make_ui, tmp_path,
                                                                 monkeypatch, target):
    st = live.state
    first, second = st.object_values()
    names = _names(st)
    seeds_for = es.BACKGROUND_SEED if target == "background" else first
    _choose(st, second, seeds_for)                  # the user went on with the second object
    scene_actions.save_scene(st, str(tmp_path / "two"), force=True)
    assert _manifest(tmp_path / "two.tagcast.json")["edit"] == {
        "object": second, "seeds_for": "background" if target == "background" else first}
    ui = _reopen(make_ui, tmp_path / "two.tagcast.json")
    assert _shown(ui, monkeypatch) == (
        names[second], "Background" if target == "background" else names[first])
    ed = es.editor(ui.state)
    assert (ed.value, ed.seed_value) == (second, seeds_for)


def test_a_scene_saved_without_the_record_opens_on_the_first_object(live, make_ui, tmp_path,
                                                                     monkeypatch):
    st = live.state
    first, second = st.object_values()
    _choose(st, second, es.BACKGROUND_SEED)
    scene_actions.save_scene(st, str(tmp_path / "two"), force=True)
    path = tmp_path / "two.tagcast.json"
    info = _manifest(path)
    del info["edit"]                                  # as tagcast wrote scenes before it
    path.write_text(json.dumps(info, indent=1))
    assert read_scene(path).edit is None
    ui = _reopen(make_ui, path)
    names = _names(ui.state)
    assert _shown(ui, monkeypatch) == (names[first], names[first])


def test_a_recorded_object_the_labels_no_longer_hold_falls_back_to_the_first(live, make_ui,
                                                                             tmp_path, monkeypatch):
    st = live.state
    first, second = st.object_values()
    scene_actions.save_scene(st, str(tmp_path / "two"), force=True)
    path = tmp_path / "two.tagcast.json"
    info = _manifest(path)
    info["edit"] = {"object": 99, "seeds_for": 98}     # no such objects
    path.write_text(json.dumps(info, indent=1))
    ui = _reopen(make_ui, path)
    names = _names(ui.state)
    assert _shown(ui, monkeypatch) == (names[first], names[first])


@pytest.mark.parametrize("edit", ["liver", {"object": "liver"}, {"object": 2, "seeds_for": True},
                                  {"object": 0}, {"seeds_for": [1]}])
def test_a_damaged_record_is_refused_in_one_line(live, tmp_path, edit):
    path = tmp_path / "two.tagcast.json"
    info = _manifest(path)
    info["edit"] = edit
    path.write_text(json.dumps(info, indent=1))
    with pytest.raises(TagcastError) as err:
        read_scene(path)
    text = str(err.value)
    assert '"edit" must hold' in text and "two.tagcast.json" in text and "\n" not in text


def test_restoring_an_autosave_brings_back_the_object_last_worked_on(live, make_ui, monkeypatch):
    st = live.state
    first, second = st.object_values()
    names = _names(st)
    _choose(st, second, es.BACKGROUND_SEED)
    autosave.Autosave().save_now(st)                # what a crashed viewer leaves behind
    assert autosave.find(st.volume).edit == {"object": second, "seeds_for": "background"}
    ui = _restore(make_ui, live)
    assert _shown(ui, monkeypatch) == (names[second], "Background")


@pytest.mark.parametrize("edit", [None, "damaged"])
def test_an_autosave_without_a_usable_record_restores_on_the_first_object(live, make_ui,
                                                                         monkeypatch, edit):
    st = live.state
    first, second = st.object_values()
    names = _names(st)
    _choose(st, second, es.BACKGROUND_SEED)
    autosave.Autosave().save_now(st)
    manifest = autosave.find(st.volume).folder / "manifest.json"
    info = _manifest(manifest)
    if edit is None:
        del info["edit"]                              # an autosave of an older tagcast
    else:
        info["edit"] = {"object": "right"}
    manifest.write_text(json.dumps(info))
    assert autosave.find(st.volume).edit is None      # still offered, without the choice
    ui = _restore(make_ui, live)
    assert _shown(ui, monkeypatch) == (names[first], names[first])
