"""The grow preview line's cut clause speaks of the objects it names: two accepted objects
re-grown, one of them cut — "54 voxels cut from lesion since its Accept stay cut", not "since
their Accept" (read so in the real window, docs/walk-session7.md)."""

from tagcast.model.state import ViewerState
from tagcast.viewer.actions import scene
from tagcast.viewer.editor.grow_preview import regrown_note

from tests.viewer.test_actions import synthetic_scene


def _state():
    st = ViewerState()
    scene.load_scene(st, *synthetic_scene())       # 3 liver, 7 lesion
    return st


def test_one_cut_object_among_two_regrown_reads_its_accept():
    line = regrown_note(_state(), [3, 7], {7: 54})
    assert "re-grows liver, lesion from their seeds" in line
    assert "54 voxels cut from lesion since its Accept stay cut" in line


def test_two_cut_objects_read_their_accept():
    line = regrown_note(_state(), [3, 7], {3: 5, 7: 54})
    assert "5 voxels cut from liver, 54 voxels cut from lesion since their Accept stay cut" in line


def test_a_barred_cut_says_only_its_object_stays_out():
    """With a barrier (the default's grow) the cut is barred for its own object alone."""
    one = regrown_note(_state(), [3, 7], {7: 54}, barred=True)
    assert "54 voxels cut from lesion since its Accept stay cut (it does not grow back into " \
           "them, other objects may)" in one
    two = regrown_note(_state(), [3, 7], {3: 5, 7: 54}, barred=True)
    assert "since their Accept stay cut (none grows back into its own, other objects may)" in two
    locked = regrown_note(_state(), [3, 7], {7: 54})
    assert "(no object grows into them)" in locked
