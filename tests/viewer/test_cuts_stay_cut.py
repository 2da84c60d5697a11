"""Cuts on an accepted object survive later grows: voxels an edit took from an accepted object
(erase, Margin shrink, Hollow, Scissors…) are never given back to it by a later Grow that
re-grows it, unless the user seeds them for it again — through undo/redo, a saved and reopened
``.seg.nrrd`` and an autosave Restore (:mod:`tagcast.viewer.editor.cuts`).

Before: a Grow that re-grew an accepted object (a new object's stroke on its voxels) flooded the
cut again — the preview said only "cuts and paint on it since its Accept are not kept"."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.segmentation import SeedGrower
from tagcast.viewer import autosave
from tagcast.viewer.actions import files, undo
from tagcast.viewer.editor import (
    cuts,
    grow_preview,
    hollow,
    margin,
    objects,
    seeds,
    smoothing,
    tools,
)
from tagcast.viewer.editor import state as es
from tagcast.viewer.editor.seeds3d import seed_voxels

from tests.viewer.opening import open_file
from tests.viewer.test_editor import _file, _seed
from tests.viewer.test_live_regrow_exact import ct  # noqa: F401 (fixture)
from tests.viewer.test_seeds_on_accepted_objects import _accepted_box_object, state  # noqa: F401
from tests.waiting import HANG_S

INSIDE_BOX = (12, 14, 14)        # a voxel of the grown box, away from the cut below


def _grow(st):
    job = grow_preview.start(st)
    assert job.wait(HANG_S), "grow did not finish"
    assert grow_preview.poll(st), job.error
    return _file(st).copy()


def _erase(st, points, radius_mm=6.0):
    tools.set_tool(st, "erase")
    es.set_brush(st, radius_mm=radius_mm)
    tools.paint_stroke(st, points, plane_axis=2)


def _cut_box(st):
    """The box grown and accepted, then a part of it erased: (box value, the cut voxels)."""
    box, grown = _accepted_box_object(st)
    _erase(st, [(20, 20, 20), (20, 24, 20), (20, 24, 24)])
    cut = (grown == box) & (_file(st) != box)
    assert cut.sum() > 50
    return box, cut


def _regrow_box_with_a_new_object(st):
    """A new object's stroke on the box's voxels: the next Grow re-grows the box from its seeds."""
    part = objects.create_object(st, "part")
    _seed(st, part, INSIDE_BOX)
    return part, _grow(st)


def test_an_erased_part_stays_cut_when_a_later_grow_regrows_the_object(state):  # noqa: F811
    box, cut = _cut_box(state)
    assert cuts.cut_counts(state.editor.seeds) == {box: int(cut.sum())}
    part, grown = _regrow_box_with_a_new_object(state)
    assert "re-grows box from its seeds" in state.status
    assert int((grown[cut] == box).sum()) == 0          # was: the cut flooded again
    # barred for the box alone: the new object grown from inside the box may take it (before
    # the barrier it was locked for every object and stayed 0: test_barrier_cuts.py)
    assert ((grown[cut] == 0) | (grown[cut] == part)).all()
    assert (f"{cut.sum()} voxels cut from box since its Accept stay cut (it does not grow back "
            "into them, other objects may)") in state.status
    assert grow_preview.accept(state)
    assert int((_file(state)[cut] == box).sum()) == 0


@pytest.mark.parametrize("tool", ["margin", "hollow", "smoothing"])
def test_what_a_label_tool_took_stays_taken(state, tool):  # noqa: F811
    box, grown = _accepted_box_object(state)
    if tool == "margin":
        margin.grow_margin(state, box, -4.0)
    elif tool == "hollow":
        hollow.hollow_object(state, box, 4.0)
    else:
        smoothing.set_smoothing(state, method="opening", mm=12.0)
        smoothing.smooth_object(state, box)
    taken = (grown == box) & (_file(state) != box)
    assert taken.sum() > 100
    part = objects.create_object(state, "part")
    kept = np.argwhere(_file(state) == box)
    _seed(state, part, tuple(int(x) for x in kept[len(kept) // 2]))   # on what is left of it:
    assert "re-grows" not in state.status                             # the box re-grows
    regrown = _grow(state)
    assert "re-grows box" in state.status
    assert int((regrown[taken] == box).sum()) == 0


def test_seeding_the_cut_for_the_object_again_gives_it_back(state):  # noqa: F811
    box, cut = _cut_box(state)
    n_cut = int(cut.sum())
    _seed(state, box, (20, 24, 20))                      # the user's word: this is the box again
    ed = state.editor
    assert sum(cuts.cut_counts(ed.seeds).values()) < n_cut
    grown = _grow(state)
    assert "re-grows box" in state.status
    assert int((grown[cut] == box).sum()) > 0
    assert int((grown[cut & cuts.is_cut(ed.seeds)] == box).sum()) == 0   # the rest stays cut


def test_the_cut_and_its_markers_are_one_undo_step(state):  # noqa: F811
    box, cut = _cut_box(state)
    ed = state.editor
    n = int(cut.sum())
    assert undo.undo(state)
    assert cuts.cut_counts(ed.seeds) == {} and (_file(state)[cut] == box).all()
    assert undo.redo(state)
    assert cuts.cut_counts(ed.seeds) == {box: n} and (_file(state)[cut] == 0).all()


def test_a_new_object_may_take_the_cut_while_the_object_stays_accepted(state):  # noqa: F811
    box, cut = _cut_box(state)
    part = objects.create_object(state, "part")
    _seed(state, part, (20, 24, 20))                     # inside the cut, on no object's voxel
    grown = _grow(state)
    assert "re-grows" not in state.status                # the box is kept as accepted
    assert int((grown[cut] == box).sum()) == 0
    assert int((grown[cut] == part).sum()) > 0           # the cut is free for the new object


def test_markers_are_no_seeds(state):  # noqa: F811
    """The seed count, the slice and 3D drawings leave the markers out; erasing seeds and Clear
    seeds leave them; deleting the object drops them."""
    box, cut = _cut_box(state)
    ed = state.editor
    n_seeds = int(((ed.seeds != 0) & ~cuts.is_cut(ed.seeds)).sum())
    assert cuts.seed_count(ed.seeds) == n_seeds
    ijk, vals = seed_voxels(ed.seeds)
    assert len(vals) == n_seeds and (vals >= es.BACKGROUND_SEED).all()
    state.cursor = np.array([20, 24, 24])
    assert cuts.is_cut(ed.seeds[:, :, 24]).any() and not cuts.is_seed(ed.seeds[:, :, 24]).any()
    from tagcast.viewer.actions import slices as slices_actions

    plain = slices_actions.slice_image(state, "axial")
    drawn = seeds.decorate_slice(state, "axial", plain.copy())
    assert np.array_equal(drawn, plain)                   # no seed on this slice, only cuts
    tools.set_tool(state, "seeds")
    seeds.set_seed_erase(state, True)
    tools.paint_stroke(state, [(20, 24, 20)], plane_axis=2)
    seeds.set_seed_erase(state, False)
    assert sum(cuts.cut_counts(ed.seeds).values()) == int(cut.sum())
    seeds.clear_seeds(state)
    assert cuts.seed_count(ed.seeds) == 0
    assert sum(cuts.cut_counts(ed.seeds).values()) == int(cut.sum())
    objects.delete_object(state, box)
    assert cuts.cut_counts(ed.seeds) == {}


def test_the_live_regrow_with_cuts_equals_a_full_grow(state):  # noqa: F811
    from tests.viewer.test_live_regrow_exact import _settle

    box, cut = _cut_box(state)
    part = objects.create_object(state, "part")
    _seed(state, part, INSIDE_BOX)
    _grow(state)
    _seed(state, es.BACKGROUND_SEED, (14, 26, 30))       # a correction dab: the live re-grow
    _settle(state)
    vol = state.volume
    full = grow_preview.full_grow(state, SeedGrower(vol.data, spacing=tuple(vol.spacing)))
    shown = _file(state)
    np.testing.assert_array_equal(shown, full)
    assert int((shown[cut] == box).sum()) == 0


def _cut_and_saved(st, tmp_path):
    box, cut = _cut_box(st)
    path = tmp_path / "cut.seg.nrrd"
    files.save_labels_file(st, path)
    return box, cut, path


def test_a_saved_and_reopened_seg_nrrd_keeps_the_cuts(state, tmp_path):  # noqa: F811
    box, cut, path = _cut_and_saved(state, tmp_path)
    from tagcast.io.seg_nrrd import read

    names = [s["name"] for s in read(path).metadata["segments"]]
    assert "box" in names and not any("cuts" in n for n in names)   # cuts are not objects
    header = path.read_bytes()[:20000]
    assert b"TagcastSeedsFor:cut-from-" in header and b"box cuts" in header
    vol = state.volume
    from tagcast.model.state import ViewerState
    from tagcast.viewer.actions import scene

    st = ViewerState()
    scene.load_scene(st, vol)
    open_file(st, path, "labels")
    assert cuts.cut_counts(es.editor(st).seeds) == {box: int(cut.sum())}
    _, grown = _regrow_box_with_a_new_object(st)
    assert "re-grows box" in st.status
    assert int((grown[cut] == box).sum()) == 0


def test_tagcast_grow_of_a_saved_seg_nrrd_leaves_the_cuts_out(state, tmp_path):  # noqa: F811
    import tagcast

    box, cut, path = _cut_and_saved(state, tmp_path)
    seg = tagcast.load_labels(str(path), like=state.volume)
    out = tagcast.grow(state.volume, seg)
    assert int((out[cut] == box).sum()) == 0 and (out[cut] == 0).all()
    assert int((out == box).sum()) > 100


def test_an_autosave_restore_keeps_the_cuts(state):  # noqa: F811
    box, cut = _cut_box(state)
    autosave.Autosave().save_now(state)
    snap = autosave.find(state.volume)
    assert snap is not None
    assert f"seed voxels, {int(cut.sum())} voxels kept cut)" in snap.describe()   # the offer says it
    autosave.restore(state, snap)
    assert cuts.cut_counts(state.editor.seeds) == {box: int(cut.sum())}
    _, grown = _regrow_box_with_a_new_object(state)
    assert int((grown[cut] == box).sum()) == 0


def saved_and_reopened_scene(tmp_path, monkeypatch, edit, name):
    """A synthetic CT opened as a scene, ``edit(state)`` -> ``(box, voxels)`` done on it, the
    scene saved as ``name`` and opened again: ``(status after the save, reopened state, box,
    voxels)``."""
    import nibabel as nib
    from tagcast.io import load_volume
    from tagcast.model.state import ViewerState
    from tagcast.viewer.actions import scene
    from tagcast.viewer.actions import scene_file as scene_actions

    from tests.viewer.test_actions import synthetic_scene

    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    monkeypatch.setenv("TAGCAST_AUTOSAVE_DIR", str(tmp_path / "autosave"))
    made, _, _ = synthetic_scene()
    nib.save(nib.Nifti1Image(made.data, made.affine), str(tmp_path / "ct.nii.gz"))
    st = ViewerState()
    scene.load_scene(st, load_volume(str(tmp_path / "ct.nii.gz")))
    box, voxels = edit(st)
    scene_actions.save_scene(st, str(tmp_path / name))
    saved_status = st.status
    again = ViewerState()
    open_file(again, tmp_path / f"{name}.tagcast.json")
    return saved_status, again, box, voxels


def test_a_saved_and_reopened_scene_keeps_the_cuts(tmp_path, monkeypatch):
    saved, again, box, cut = saved_and_reopened_scene(tmp_path, monkeypatch, _cut_box, "cut")
    n = int(cut.sum())
    assert f"{n} voxels kept cut" in saved
    assert f"{n} voxels kept cut" in again.status, again.status
    assert cuts.cut_counts(es.editor(again).seeds) == {box: n}
    _, grown = _regrow_box_with_a_new_object(again)
    assert "re-grows box" in again.status
    assert int((grown[cut] == box).sum()) == 0


def test_merging_gives_the_cuts_to_the_kept_object(state):  # noqa: F811
    box, cut = _cut_box(state)
    other = objects.create_object(state, "other")
    tools.set_tool(state, "paint")
    es.set_value(state, other)
    es.set_brush(state, radius_mm=2.0)
    tools.paint_stroke(state, [(36, 36, 12)], plane_axis=2)      # an object of its own
    into = objects.merge_objects(state, [box, other], into=other)
    assert into == other
    assert cuts.cut_counts(state.editor.seeds) == {other: int(cut.sum())}
    assert undo.undo(state)
    assert cuts.cut_counts(state.editor.seeds) == {box: int(cut.sum())}


def test_painting_the_object_back_clears_the_mark_and_another_objects_paint_keeps_it(state):  # noqa: F811
    box, cut = _cut_box(state)
    ed = state.editor
    n = int(cut.sum())
    tools.set_tool(state, "paint")
    es.set_value(state, box)
    es.set_brush(state, radius_mm=2.0)
    tools.paint_stroke(state, [(20, 24, 20)], plane_axis=2)      # the box painted back there
    back = cut & (_file(state) == box)
    assert back.any() and not cuts.is_cut(ed.seeds[back]).any()
    assert sum(cuts.cut_counts(ed.seeds).values()) == n - int(back.sum())
    other = objects.create_object(state, "other")
    es.set_value(state, other)
    tools.paint_stroke(state, [(14, 20, 20)], plane_axis=2)      # another object over the box
    taken = (_file(state) == other)
    marked = ed.seeds[taken] == cuts.cut_marker(box)              # cut from the box, now other
    assert marked.sum() > 0 and (marked | cuts.is_seed(ed.seeds[taken])).all()
    _, grown = _regrow_box_with_a_new_object(state)
    assert "re-grows box" in state.status
    assert (grown[taken] == other).all()                         # kept, not given to the box


def test_on_the_real_ct_a_cut_stays_cut_and_the_live_regrow_equals_grow(ct):  # noqa: F811
    """The shared CT: three organs grown from strokes and accepted, the first cut back by
    Scissors through every slice, then a correction stroke for it: the live re-grow settles on
    what a full Grow of the same seeds gives (cuts kept), voxel for voxel, and the cut stays
    cut."""
    from tagcast.viewer.editor import scissors

    from tests.viewer.test_live_regrow_exact import _grown_organs, _inside, _settle, _stroke

    st, truth = ct
    organs = _grown_organs(st, truth, 3)
    assert grow_preview.accept(st)
    first = int(organs[0])
    before = st.labels.original().copy()
    pts = np.argwhere(before == first)
    lo, hi = pts.min(0), pts.max(0)
    mid = (lo + hi) // 2                                 # the object's half past its middle
    scissors.set_scissors(st, operation="erase_inside", every_object=False, slice_only=False)
    es.set_value(st, first)
    scissors.cut_in_slice(st, [(int(mid[0]), int(lo[1])), (int(hi[0]) + 1, int(lo[1])),
                               (int(hi[0]) + 1, int(hi[1]) + 1), (int(mid[0]), int(hi[1]) + 1)], 2)
    cut = (before == first) & (st.labels.original() != first)
    assert cut.sum() > 200
    _stroke(st, first, _inside(truth, first, 1))       # a correction: the object re-grows
    grow_preview.start(st)
    _settle(st)
    _stroke(st, es.BACKGROUND_SEED, (5, 50, 15))        # one more dab: a live re-grow
    _settle(st)
    assert "stay cut" in st.status, st.status
    shown = st.labels.original()
    vol = st.volume
    assert np.array_equal(shown, grow_preview.full_grow(st, SeedGrower(vol.data,
                                                                       spacing=tuple(vol.spacing))))
    assert int((shown[cut] == first).sum()) == 0


def test_the_seeds_section_counts_the_cut_voxels_apart(make_ui, monkeypatch):
    from tests.viewer.imgui_calls import calls_in_one_frame
    from tests.viewer.test_actions import synthetic_scene

    vol, _, _ = synthetic_scene()
    ui = make_ui((1100, 900), scene=(vol, None, None), tab="Edit")
    st = ui.state
    box, cut = _cut_box(st)
    tools.set_tool(st, "seeds")
    shown = [args[0] for args in calls_in_one_frame(ui, monkeypatch, "text_disabled")]
    n_seeds = cuts.seed_count(st.editor.seeds)
    assert f"{n_seeds} seed voxels, {int(cut.sum())} voxels kept cut since Accept" in shown, \
        [t for t in shown if "seed" in t]


def test_a_grow_over_other_objects_keeps_the_cuts_too(state):  # noqa: F811
    box, cut = _cut_box(state)
    seeds.set_grow_overwrite(state, True)
    _, grown = _regrow_box_with_a_new_object(state)
    assert "stay cut" in state.status
    assert int((grown[cut] == box).sum()) == 0
