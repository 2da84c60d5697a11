"""Correction seeds painted over an accepted object take: a seed voxel never changes label.

Walkthrough on the shared CT: the accepted liver had flooded into the spleen; the spleen's seeds
painted there were dropped without a word (14 of its 15 seed voxels lay on the liver, which
stayed locked as accepted), and background seeds painted on the liver's overflow did nothing."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.model.state import ViewerState
from tagcast.viewer.actions import scene
from tagcast.viewer.editor import grow_preview, objects
from tagcast.viewer.editor import state as es

from tests.viewer.test_actions import synthetic_scene
from tests.viewer.test_editor import _file, _seed
from tests.waiting import HANG_S



def _grow_and_accept(state):
    job = grow_preview.start(state)
    assert job.wait(HANG_S), "grow did not finish"
    assert grow_preview.poll(state), job.error
    assert grow_preview.accept(state)
    return _file(state).copy()


@pytest.fixture
def state(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    monkeypatch.setenv("TAGCAST_AUTOSAVE_DIR", str(tmp_path / "autosave"))
    vol, _, _ = synthetic_scene()                 # the volume only: no labels loaded
    s = ViewerState()
    scene.load_scene(s, vol)
    return s


def _accepted_box_object(state):
    """Object 'box' grown from one stroke in the 60 HU box, with background seeds in the body,
    and accepted."""
    first = objects.create_object(state, "box")
    _seed(state, first, (16, 20, 20))
    _seed(state, es.BACKGROUND_SEED, (36, 12, 10))
    grown = _grow_and_accept(state)
    assert (grown == first).sum() > 100
    return first, grown


def test_a_new_objects_seeds_on_an_accepted_object_keep_their_label(state):
    first, grown = _accepted_box_object(state)
    second = objects.create_object(state, "part")
    assert state.editor.seed_value == second
    _seed(state, second, (12, 14, 14))            # inside the accepted box: "this is 'part'"
    seeded = state.editor.seeds == second
    assert (grown[seeded] == first).all()
    _grow_and_accept(state)
    assert (_file(state)[seeded] == second).all()


def test_background_seeds_on_an_accepted_object_take_its_voxels_back(state):
    first, grown = _accepted_box_object(state)
    _seed(state, es.BACKGROUND_SEED, (12, 14, 14))   # a correction: this is not 'box'
    seeded = state.editor.seeds == es.BACKGROUND_SEED
    assert (grown[seeded & (np.indices(grown.shape)[2] == 14)] == first).all()
    _grow_and_accept(state)
    assert (_file(state)[seeded] == 0).all()


def test_objects_opened_with_their_seeds_stay_as_saved_when_a_new_object_grows(state, tmp_path):
    """Saved (.seg.nrrd keeps the seeds), opened again, a new object grown: the earlier object
    was re-grown from its saved seeds and lost the corrections painted after its Accept (67
    voxels of an erase came back); in the session that made it, it stays as accepted."""
    from tagcast.viewer.actions import files
    from tagcast.viewer.editor import tools

    from tests.viewer.opening import open_file

    first, _ = _accepted_box_object(state)
    tools.set_tool(state, "erase")
    es.set_brush(state, radius_mm=6.0)
    tools.paint_stroke(state, [(16, 20, 30)], plane_axis=2)    # a correction after the Accept
    corrected = _file(state) == first
    out = tmp_path / "organs.seg.nrrd"
    files.save_labels_file(state, out)

    again = ViewerState()
    scene.load_scene(again, state.volume)
    open_file(again, out, "labels")
    assert first in set(np.unique(es.editor(again).seeds))     # the seeds came back
    second = objects.create_object(again, "ball")
    _seed(again, second, (32, 30, 24))
    _grow_and_accept(again)
    assert np.array_equal(_file(again) == first, corrected)
    assert (_file(again) == second).sum() > 50


def test_objects_restored_from_the_autosave_stay_as_they_were_when_a_new_object_grows(state):
    """The same after a crash: the restored objects keep their corrections."""
    from tagcast.viewer import autosave
    from tagcast.viewer.editor import tools

    first, _ = _accepted_box_object(state)
    tools.set_tool(state, "erase")
    es.set_brush(state, radius_mm=6.0)
    tools.paint_stroke(state, [(16, 20, 30)], plane_axis=2)
    corrected = _file(state) == first
    autosave.Autosave().save_now(state)

    again = ViewerState()
    scene.load_scene(again, state.volume)
    autosave.restore(again, autosave.find(again.volume))
    second = objects.create_object(again, "ball")
    _seed(again, second, (32, 30, 24))
    _grow_and_accept(again)
    assert np.array_equal(_file(again) == first, corrected)
