"""Delete object with seeds painted for it: the next Grow brought it back as "label 2" (its
seeds stayed in the seed layer, its name gone), and the seed brush kept painting for it.  A
deleted object's seeds are left out of the grow (Ctrl+Z of the delete brings them back in), and
the seed brush no longer targets it."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.errors import TagcastError
from tagcast.viewer.actions import undo as undo_actions
from tagcast.viewer.editor import grow_preview, objects, tools
from tagcast.viewer.editor import state as es

from tests.viewer.test_editor import _file, _seed
from tests.viewer.test_seeds_on_accepted_objects import state  # noqa: F401
from tests.waiting import HANG_S


def _grow(st):
    job = grow_preview.start(st)
    assert job.wait(HANG_S), "grow did not finish"
    assert grow_preview.poll(st), job.error
    return _file(st).copy()


def test_a_deleted_objects_seeds_do_not_bring_it_back(state):  # noqa: F811
    box = objects.create_object(state, "box")
    _seed(state, box, (16, 20, 20))
    _seed(state, es.BACKGROUND_SEED, (36, 12, 10))
    ball = objects.create_object(state, "ball")
    _seed(state, ball, (32, 30, 24))
    objects.delete_object(state, ball)
    assert state.editor.seed_value != ball
    grown = _grow(state)
    assert ball not in set(np.unique(grown)) and (grown == box).sum() > 100
    assert state.object_values() == [box]
    grow_preview.discard(state)
    undo_actions.undo(state)                       # the delete undone: the ball grows again
    assert ball in _grow(state)


def test_the_seed_brush_asks_for_an_object_after_its_object_is_deleted(state):  # noqa: F811
    v = objects.create_object(state, "cyst")
    objects.delete_object(state, v)
    tools.set_tool(state, "seeds")
    with pytest.raises(TagcastError, match="choose the object the seeds are for"):
        tools.paint_stroke(state, [(10, 10, 10)], plane_axis=2)
