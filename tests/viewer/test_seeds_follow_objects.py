"""The grow seeds follow the objects they are for, in the same undo step as the labels.

Delete kept a deleted object's seeds in the seed layer: saved with the labels, and grown again
as soon as its value was used for a new object.  Split into objects left a piece's seeds with the
object it was split from, Remove small left a removed piece's seeds (the next Grow of the
object grew the piece back), and Logical add left the modifier's seeds on voxels that now belong
to the object (the next Grow took them back for the modifier).  Each test checks the seed
layer the user saves (a .seg.nrrd's second layer) and that one Ctrl+Z puts labels and seeds back
together."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.viewer.actions import files
from tagcast.viewer.actions import undo as undo_actions
from tagcast.viewer.editor import grow_preview, islands, logical, objects
from tagcast.viewer.editor import state as es

from tests.viewer.test_editor import _file, _seed, state  # noqa: F401
from tests.waiting import HANG_S


def _counts(st) -> dict:
    """{target: seed voxels} of the seed layer."""
    seeds = st.editor.seeds
    vals, n = np.unique(seeds[seeds != 0], return_counts=True)
    return {int(v): int(c) for v, c in zip(vals, n)}


def _saved_seed_counts(st, path) -> dict:
    from tagcast.io.seg_nrrd import read_seeds

    files.save_labels_file(st, str(path))
    seeds, _ = read_seeds(str(path))
    vals, n = np.unique(seeds[seeds != 0], return_counts=True)
    return {int(v): int(c) for v, c in zip(vals, n)}


def test_delete_removes_the_objects_seeds_and_one_undo_brings_both_back(state, tmp_path):  # noqa: F811
    _seed(state, 3, (16, 20, 20))
    _seed(state, 7, (32, 30, 24))                 # in the lesion ball
    _seed(state, es.BACKGROUND_SEED, (40, 40, 5))
    before = _counts(state)
    labels_before = _file(state).copy()
    steps = len(state.history.undo_stack)
    objects.delete_object(state, 7)
    assert 7 not in _counts(state) and _counts(state)[3] == before[3]
    assert _counts(state)[es.BACKGROUND_SEED] == before[es.BACKGROUND_SEED]
    assert "seed voxel" in state.status            # "deleted 7: lesion and its 13 seed voxels"
    assert 7 not in _saved_seed_counts(state, tmp_path / "after-delete.seg.nrrd")
    assert len(state.history.undo_stack) == steps + 1          # one step for both layers
    undo_actions.undo(state)
    assert _counts(state) == before and np.array_equal(_file(state), labels_before)


def test_a_new_object_given_a_deleted_objects_value_grows_nothing_from_its_seeds(state):  # noqa: F811
    _seed(state, 3, (16, 20, 20))
    _seed(state, 7, (32, 30, 24))
    _seed(state, es.BACKGROUND_SEED, (40, 40, 5))
    objects.delete_object(state, 7)
    objects.create_object(state, "cyst", value=7)  # the value used again
    job = grow_preview.start(state)
    assert job.wait(HANG_S) and grow_preview.poll(state), job.error
    assert not (_file(state) == 7).any()           # the old seeds grew the cyst where the ball was


def _cut_box_in_two(st):
    """The liver box (3) cut into two halves along k (a slab of 0 between them)."""
    st.labels.ids[8:24, 10:30, 22:26] = 0
    st.labels_changed(None)


def test_split_gives_each_piece_the_seeds_lying_on_it(state, tmp_path):  # noqa: F811
    _cut_box_in_two(state)
    _seed(state, 3, (16, 20, 14))                  # on the first half
    _seed(state, 3, (16, 20, 32))                  # on the second half
    near = state.editor.seeds[:, :, :22] == 3
    far = state.editor.seeds[:, :, 26:] == 3
    made = islands.split_islands(state, 3, background=False)
    assert len(made) == 1
    piece = made[0][0]
    lab = _file(state)
    big = 3 if (lab == 3)[:, :, :22].any() else piece      # the halves are the same size
    seeds = state.editor.seeds
    assert (seeds[:, :, :22][near] == big).all()
    assert (seeds[:, :, 26:][far] == (piece if big == 3 else 3)).all()
    assert (lab[seeds > 0] == seeds[seeds > 0]).all()       # every seed on its own object
    saved = _saved_seed_counts(state, tmp_path / "split.seg.nrrd")
    assert saved[3] == int(near.sum()) and saved[piece] == int(far.sum())
    undo_actions.undo(state)
    assert set(_counts(state)) == {3} and not (_file(state) == piece).any()


def test_remove_small_takes_the_removed_pieces_seeds_away(state):  # noqa: F811
    state.labels.ids[8:24, 10:30, 30:38] = 0               # the box's end cut off ...
    state.labels.ids[8:12, 10:14, 34:38] = state.labels.compact_of(3)   # ... a small piece beyond
    state.labels_changed(None)
    _seed(state, 3, (16, 20, 20))
    _seed(state, 3, (10, 12, 36))                  # on the small piece (64 voxels)
    on_small = int((state.editor.seeds[8:12, 10:14, 34:38] == 3).sum())
    total = _counts(state)[3]
    assert on_small > 0
    islands.set_min_voxels(state, 100)
    islands.remove_small(state, 3, background=False)
    assert not (_file(state)[8:12, 10:14, 34:38] == 3).any()
    assert _counts(state)[3] == total - on_small            # the piece's seeds went with it
    undo_actions.undo(state)
    assert _counts(state)[3] == total


def test_logical_add_makes_the_modifiers_seeds_the_objects(state):  # noqa: F811
    _seed(state, 3, (16, 20, 20))
    _seed(state, 7, (32, 30, 24))
    before = _counts(state)
    logical.apply_logical(state, 3, op="add", modifier=7)
    assert not (_file(state) == 7).any()
    assert _counts(state) == {3: before[3] + before[7]}     # the ball's voxels, and its seeds
    undo_actions.undo(state)
    assert _counts(state) == before and (_file(state) == 7).any()


# ---- edits that give voxels to an object (WALK2's report: painted / thresholded objects lost
# the voxels that lay under background seeds painted before them, at the next object's Grow) ---
@pytest.fixture
def no_labels(tmp_path, monkeypatch):
    """The synthetic scan alone: no labels loaded, every object made in the editor."""
    from tagcast.model.state import ViewerState
    from tagcast.viewer.actions import scene

    from tests.viewer.test_actions import synthetic_scene

    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    monkeypatch.setenv("TAGCAST_AUTOSAVE_DIR", str(tmp_path / "autosave"))
    st = ViewerState()
    scene.load_scene(st, synthetic_scene()[0])
    return st


def _grow_and_accept(st):
    job = grow_preview.start(st)
    assert job.wait(HANG_S) and grow_preview.poll(st), job.error
    assert grow_preview.accept(st)
    return _file(st).copy()


def _paint(st, value, ijk, mm=6.0):
    from tagcast.viewer.editor import tools

    tools.set_tool(st, "paint")
    es.set_value(st, value)
    es.set_brush(st, radius_mm=mm)
    tools.paint_stroke(st, [ijk], plane_axis=2)


def test_a_painted_object_keeps_its_voxels_under_earlier_background_seeds(no_labels):
    st = no_labels
    _seed(st, es.BACKGROUND_SEED, (16, 20, 20))    # background seeds first ...
    _seed(st, es.BACKGROUND_SEED, (40, 40, 5))
    box = objects.create_object(st, "box")
    _paint(st, box, (16, 20, 20))                  # ... then an object painted over one
    painted = _file(st) == box
    assert not (st.editor.seeds[painted] == es.BACKGROUND_SEED).any()   # the seed under it went
    assert (st.editor.seeds == es.BACKGROUND_SEED).any()                # the other one stays
    undo_actions.undo(st)                          # one Ctrl+Z: the stroke and the seed back
    assert st.editor.seeds[16, 20, 20] == es.BACKGROUND_SEED and not (_file(st) == box).any()
    undo_actions.redo(st)
    assert st.editor.seeds[16, 20, 20] == 0 and (_file(st)[painted] == box).all()
    ball = objects.create_object(st, "ball")
    _seed(st, ball, (32, 30, 24))
    after = _grow_and_accept(st)
    assert (after[painted] == box).all()           # the next object's Grow left it whole


def test_threshold_over_background_seeds_takes_them_away(no_labels):
    from tagcast.viewer.editor import threshold

    st = no_labels
    _seed(st, es.BACKGROUND_SEED, (16, 20, 20))    # in the 60 HU box of the scan
    box = objects.create_object(st, "box")
    threshold.set_threshold(st, low=55, high=65)
    threshold.apply_threshold(st, box)
    made = _file(st) == box
    assert made[16, 20, 20] and not (st.editor.seeds[made] == es.BACKGROUND_SEED).any()


def test_erase_takes_the_erased_objects_seeds_away(state):  # noqa: F811
    from tagcast.viewer.editor import tools

    _seed(state, 3, (16, 20, 20))
    n = _counts(state)[3]
    tools.set_tool(state, "erase")
    es.set_brush(state, radius_mm=8.0)
    tools.paint_stroke(state, [(16, 20, 20)], plane_axis=2)
    assert 3 not in _counts(state) and n > 0
    undo_actions.undo(state)
    assert _counts(state)[3] == n


def test_an_object_given_seeds_by_an_edit_is_not_regrown_by_the_next_grow(state):  # noqa: F811
    _seed(state, 7, (32, 30, 24))                  # the ball's seeds (the box has none)
    _seed(state, es.BACKGROUND_SEED, (40, 40, 5))
    logical.apply_logical(state, 3, op="add", modifier=7)   # the box takes the ball and its seeds
    box_now = _file(state) == 3
    v = objects.create_object(state, "spot")
    _seed(state, v, (40, 12, 30))
    job = grow_preview.start(state)
    assert job.wait(HANG_S) and grow_preview.poll(state), job.error
    grown = _file(state)
    assert (grown[box_now] == 3).all() and (grown == 3).sum() == box_now.sum()
