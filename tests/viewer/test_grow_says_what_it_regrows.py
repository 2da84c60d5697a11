"""A Grow that re-grows an accepted object from its seeds says so in the preview line: paint
added to it since its Accept is grown again (its cuts since stay cut: test_cuts_stay_cut.py), and
Discard leaves it as it was.  CT walk (docs/walk-ct-tools.md): a scene reopened with the liver cut
back by Scissors (6071 voxels); a new object's strokes touched the liver, and its Grow re-grew
the liver from its seeds into the cut region (+7487 voxels there) — the line said only
'grow preview: 6 objects: Accept or Discard'."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

from tagcast.viewer.editor import grow_preview, objects

from tests.viewer.test_editor import _seed
from tests.viewer.test_seeds_on_accepted_objects import _accepted_box_object, state  # noqa: F401
from tests.waiting import HANG_S


def _grow(state):
    job = grow_preview.start(state)
    assert job.wait(HANG_S), "grow did not finish"
    assert grow_preview.poll(state), job.error


def test_a_new_objects_stroke_on_an_accepted_object_names_the_regrow(state):  # noqa: F811
    first, grown = _accepted_box_object(state)
    second = objects.create_object(state, "part")
    _seed(state, second, (12, 14, 14))                # on the accepted box's voxels
    _grow(state)
    line = state.status
    assert "re-grows box from its seeds" in line
    # what Discard does, unmistakably (WALK5: "Discard keeps them" read as if Discard kept the grow)
    assert line.endswith("Discard leaves it as it was"), line
    assert "since its Accept" in line


def test_a_grow_that_keeps_the_accepted_objects_says_nothing_of_it(state):  # noqa: F811
    first, grown = _accepted_box_object(state)
    second = objects.create_object(state, "other")
    _seed(state, second, (36, 36, 12))                # away from the box, on no object
    assert grown[36, 36, 12] == 0
    _grow(state)
    assert "re-grows" not in state.status and state.status.startswith("grow preview")


def test_undoing_a_later_accept_keeps_the_earlier_object_accepted(state):  # noqa: F811
    """The Accept of a second object re-marked the first (kept, not re-grown) as accepted by
    itself; undoing that Accept then left the first unaccepted, and the next Grow re-grew it
    from its seeds without a word (CT walk: liver, spleen and kidney_left all changed, 9500
    voxels, after Ctrl+Z of kidney_right's Accept and a new Grow)."""
    from tagcast.viewer.actions import undo

    first, grown = _accepted_box_object(state)
    before = (grown == first)
    second = objects.create_object(state, "other")
    _seed(state, second, (36, 36, 12))
    _grow(state)
    assert "re-grows" not in state.status
    assert grow_preview.accept(state)
    assert undo.undo(state)                            # the second object's Accept undone
    _grow(state)
    assert "re-grows" not in state.status
    assert grow_preview.accept(state)
    lab = state.labels.original()
    assert ((lab == first) == before).all()            # the box kept as it was accepted


def test_after_undoing_the_accept_the_regrow_is_still_named(state):  # noqa: F811
    """Ctrl+Z of the Accept of a grow that re-grew the box, then Grow again: the box is
    re-grown again (its labels are those from before the undone grow), and the line says so."""
    from tagcast.viewer.actions import undo

    first, grown = _accepted_box_object(state)
    second = objects.create_object(state, "part")
    _seed(state, second, (12, 14, 14))                # on the accepted box's voxels
    _grow(state)
    assert "re-grows box" in state.status
    assert grow_preview.accept(state)
    assert undo.undo(state)
    _grow(state)
    assert "re-grows box" in state.status
