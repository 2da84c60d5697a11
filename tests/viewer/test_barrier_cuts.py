"""Cuts bar only their own object: after a cut from an accepted object V (erase, Scissors …)
and a Grow that re-grows V, V never takes a cut voxel back, while a new object seeded in the
cut, a neighbour or the background may take it (:func:`tagcast.viewer.editor.cuts.barrier_of`,
the grower's ``barrier``).  Undo gives the labels from before.

Before: the cut was *locked* for every object while V re-grew, so a new object seeded in it
left it a hole (VIEWER2, note11 item (e): 173 voxels on the shared CT)."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.segmentation import SeedGrower
from tagcast.viewer.actions import undo
from tagcast.viewer.editor import cuts, grow_preview, objects
from tagcast.viewer.editor import seeds as seeds_effect
from tagcast.viewer.editor import state as es

from tests.viewer.test_cuts_stay_cut import INSIDE_BOX, _cut_box, _grow
from tests.viewer.test_editor import _file, _seed
from tests.viewer.test_live_regrow_exact import ct  # noqa: F401 (fixture)
from tests.viewer.test_seeds_on_accepted_objects import state  # noqa: F401 (fixture)

IN_CUT = (20, 24, 20)            # a voxel of the erased part of the box


def _barrier_method(st, method="adaptive"):
    seeds_effect.set_grow_method(st, method)
    assert grow_preview.takes_barrier(method)


def _new_object_in_the_cut_while_the_box_regrows(st):
    """A new object 'part' seeded inside the cut and on the box (so the box re-grows)."""
    part = objects.create_object(st, "part")
    _seed(st, part, IN_CUT)
    _seed(st, part, INSIDE_BOX)
    return part, _grow(st)


def test_the_cut_object_never_takes_its_cut_back_and_the_new_object_takes_it(state):  # noqa: F811
    _barrier_method(state)
    box, cut = _cut_box(state)
    part, grown = _new_object_in_the_cut_while_the_box_regrows(state)
    assert "re-grows box from its seeds" in state.status
    assert int((grown[cut] == box).sum()) == 0
    assert (grown[cut] == part).mean() > 0.9           # was 0: the cut stayed a locked hole
    marked = cuts.cut_counts(state.editor.seeds)[box]   # the cut less part's seed on it
    assert 0 < marked < int(cut.sum())
    assert (f"{marked} voxels cut from box since its Accept stay cut (it does not grow "
            "back into them, other objects may)") in state.status


def test_without_a_barrier_the_cut_stays_a_hole_for_the_new_object(state):  # noqa: F811
    """A grow method that cannot honour a barrier (``vote``) locks the cut for every object, as
    before: the new object seeded in it gets only its seed voxels there."""
    seeds_effect.set_grow_method(state, "vote")
    assert not grow_preview.takes_barrier("vote")
    box, cut = _cut_box(state)
    part, grown = _new_object_in_the_cut_while_the_box_regrows(state)
    assert int((grown[cut] == box).sum()) == 0
    seeded = cut & (state.editor.seeds == part)
    assert int((grown[cut & ~seeded] == part).sum()) == 0
    assert "no object grows into them" in state.status


def test_the_cut_goes_where_a_grow_with_the_barrier_sends_it(state):  # noqa: F811
    """No new object in the cut: the box re-grows (another object's seed on it) and the cut goes
    to whatever else reaches it — here the new object 'part' grown from inside the box — as
    the grower with the barrier gives, voxel for voxel."""
    _barrier_method(state)
    box, cut = _cut_box(state)
    part = objects.create_object(state, "part")
    _seed(state, part, INSIDE_BOX)
    grown = _grow(state)
    assert int((grown[cut] == box).sum()) == 0
    vol = state.volume
    np.testing.assert_array_equal(
        grown, grow_preview.full_grow(state, SeedGrower(vol.data, spacing=tuple(vol.spacing),
                                                        method="adaptive")))
    seeds_in, kw = grow_preview.grow_call(state)
    assert (kw["barrier"][cut] == box).all() and int((kw["barrier"] != 0).sum()) == int(cut.sum())
    assert int((grown[cut] != 0).sum()) > 0               # taken by another object: not a hole


def test_accept_then_undo_restores_the_cut_and_its_markers(state):  # noqa: F811
    _barrier_method(state)
    box, cut = _cut_box(state)
    before = _file(state).copy()
    part, _ = _new_object_in_the_cut_while_the_box_regrows(state)
    assert grow_preview.accept(state)
    after = _file(state).copy()
    assert int((after[cut] == part).sum()) > 0
    assert undo.undo(state)
    np.testing.assert_array_equal(_file(state), before)
    assert cuts.cut_counts(state.editor.seeds)[box] > 0
    assert undo.redo(state)
    np.testing.assert_array_equal(_file(state), after)


def test_a_grow_that_keeps_the_box_accepted_sets_no_barrier(state):  # noqa: F811
    _barrier_method(state)
    box, cut = _cut_box(state)
    part = objects.create_object(state, "part")
    _seed(state, part, IN_CUT)                 # on no object's voxel: the box stays accepted
    _, kw = grow_preview.grow_call(state)
    assert "barrier" not in kw and box in kw["model_only"]
    grown = _grow(state)
    assert "re-grows" not in state.status
    assert int((grown[cut] == box).sum()) == 0 and int((grown[cut] == part).sum()) > 0


@pytest.mark.parametrize("method", ["adaptive", "growcut"])
def test_on_the_real_ct_the_live_regrow_with_a_barrier_equals_grow(ct, method):  # noqa: F811
    """The shared CT: three organs grown and accepted, the first cut by Scissors, a new object
    seeded in the cut and a correction on the first organ (it re-grows, barred from its cut);
    then a background dab: the live re-grow settles on what a full Grow of the same seeds and
    barrier gives, voxel for voxel; the organ takes none of its cut, the new object most."""
    from tagcast.viewer.editor import scissors

    from tests.viewer.test_live_regrow_exact import _grown_organs, _inside, _settle, _stroke

    st, truth = ct
    _barrier_method(st, method)
    organs = _grown_organs(st, truth, 3)
    assert grow_preview.accept(st)
    first = int(organs[0])
    before = st.labels.original().copy()
    pts = np.argwhere(before == first)
    lo, hi = pts.min(0), pts.max(0)
    mid = (lo + hi) // 2
    scissors.set_scissors(st, operation="erase_inside", every_object=False, slice_only=False)
    es.set_value(st, first)
    scissors.cut_in_slice(st, [(int(mid[0]), int(lo[1])), (int(hi[0]) + 1, int(lo[1])),
                               (int(hi[0]) + 1, int(hi[1]) + 1), (int(mid[0]), int(hi[1]) + 1)], 2)
    cut = (before == first) & (st.labels.original() != first)
    assert cut.sum() > 200
    new = objects.create_object(st, "in the cut")
    inside = np.argwhere(cut)
    _stroke(st, new, tuple(int(x) for x in inside[len(inside) // 2]))
    _stroke(st, first, _inside(truth, first, 1))        # a correction: the organ re-grows
    grow_preview.start(st)
    _settle(st)
    _stroke(st, es.BACKGROUND_SEED, (5, 50, 15))        # one more dab: a live re-grow
    _settle(st)
    assert "other objects may" in st.status, st.status
    shown = st.labels.original()
    vol = st.volume
    full = grow_preview.full_grow(st, SeedGrower(vol.data, spacing=tuple(vol.spacing),
                                                 method=method))
    np.testing.assert_array_equal(shown, full)
    assert int((shown[cut] == first).sum()) == 0
    assert int((shown[cut] == new).sum()) > 0


def _saved_cut_with_a_new_object_in_it(st, tmp_path):
    """The box cut, a new object seeded in the cut (no grow), the segmentation saved with its
    seed layer: (box, part, cut, path)."""
    from tagcast.viewer.actions import files

    box, cut = _cut_box(st)
    part = objects.create_object(st, "part")
    _seed(st, part, IN_CUT)
    path = tmp_path / "cut.seg.nrrd"
    files.save_labels_file(st, path)
    return box, part, cut, path


@pytest.mark.parametrize("method, barred", [("adaptive", True), ("vote", False)])
def test_tagcast_grow_of_a_seed_layer_bars_the_cut_for_its_object_only(state, tmp_path,  # noqa: F811
                                                                        method, barred):
    import tagcast

    box, part, cut, path = _saved_cut_with_a_new_object_in_it(state, tmp_path)
    seg = tagcast.load_labels(str(path), like=state.volume)
    out = tagcast.grow(state.volume, seg, method=method)
    seeded = cut & (np.asarray(seg.metadata["seeds"]) == part)
    assert int((out[cut] == box).sum()) == 0
    assert int((out == box).sum()) > 100
    if barred:       # the new object takes the cut
        assert (out[cut & ~seeded] == part).mean() > 0.9
    else:            # the method cannot bar one object: the cut stays out of the grow
        assert (out[cut & ~seeded] == 0).all()


def test_tagcast_grow_cli_of_a_seed_layer_bars_the_cut_for_its_object_only(state, tmp_path):  # noqa: F811
    import nibabel as nib
    from tagcast.cli.main import main
    from tagcast.io import load_labels

    box, part, cut, path = _saved_cut_with_a_new_object_in_it(state, tmp_path)
    vol = state.volume
    image = tmp_path / "ct.nii.gz"
    nib.save(nib.Nifti1Image(vol.data, vol.affine), str(image))
    out_path = tmp_path / "grown.nii.gz"
    assert main(["grow", str(image), "--seeds", str(path), "-o", str(out_path),
                 "--method", "adaptive"]) == 0
    out = load_labels(str(out_path), like=vol).original()
    assert int((out[cut] == box).sum()) == 0
    assert (out[cut] == part).mean() > 0.9
    np.testing.assert_array_equal(
        out, tagcast_grow(vol, path, "adaptive"))             # the CLI is the API's grow


def tagcast_grow(vol, path, method):
    import tagcast

    return tagcast.grow(vol, tagcast.load_labels(str(path), like=vol), method=method)
