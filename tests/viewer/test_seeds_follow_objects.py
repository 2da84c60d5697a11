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
