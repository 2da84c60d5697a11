"""Corrections that always take: what the user adds to an accepted object after its Accept —
paint, Threshold, Margin grow, Logical add, any tool — stays that object through later Grows
(of it or of other objects), undo/redo, a saved and reopened ``.seg.nrrd`` or scene and an
autosave Restore.  The record is a "kept for V" marker in the seed layer
(:mod:`tagcast.viewer.editor.cuts`), as cuts are recorded by "cut from V" markers.

Before: a Grow that re-grew an accepted object (a new object's stroke on its voxels) grew it
again from its seeds alone, and the paint added since its Accept was dropped — the preview
said only "paint added since its Accept is grown again"."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
from tagcast.segmentation import SeedGrower
from tagcast.viewer import autosave
from tagcast.viewer.actions import files, undo
from tagcast.viewer.editor import cuts, grow_preview, margin, objects, seeds, tools
from tagcast.viewer.editor import state as es

from tests.viewer.opening import open_file
from tests.viewer.test_cuts_stay_cut import (
    INSIDE_BOX,
    _erase,
    _grow,
    _regrow_box_with_a_new_object,
    saved_and_reopened_scene,
)
from tests.viewer.test_editor import _file, _seed
from tests.viewer.test_seeds_on_accepted_objects import _accepted_box_object, state  # noqa: F401

ADDED_AT = [(14, 34, 20), (18, 35, 20), (18, 35, 24)]   # body beside the box: not box-like


def _paint(st, value, points, radius_mm=4.0):
    tools.set_tool(st, "paint")
    es.set_value(st, value)
    es.set_brush(st, radius_mm=radius_mm)
    tools.paint_stroke(st, points, plane_axis=2)


def _added_box(st):
    """The box grown and accepted, then paint added to it outside what it grew: (box, added)."""
    box, grown = _accepted_box_object(st)
    _paint(st, box, ADDED_AT)
    added = (grown != box) & (_file(st) == box)
    assert added.sum() > 50
    return box, added


def test_paint_added_after_accept_stays_when_a_later_grow_regrows_the_object(state):  # noqa: F811
    box, added = _added_box(state)
    assert cuts.kept_counts(state.editor.seeds) == {box: int(added.sum())}
    _, grown = _regrow_box_with_a_new_object(state)
    assert "re-grows box from its seeds" in state.status
    assert (grown[added] == box).all()                  # was: dropped by the re-grow
    assert f"{int(added.sum())} voxels added to box since its Accept stay box" in state.status
    assert grow_preview.accept(state)
    assert (_file(state)[added] == box).all()


def test_what_margin_grew_after_accept_stays(state):  # noqa: F811
    box, grown = _accepted_box_object(state)
    margin.grow_margin(state, box, 4.0)
    added = (grown != box) & (_file(state) == box)
    assert added.sum() > 100
    _, regrown = _regrow_box_with_a_new_object(state)
    assert "re-grows box" in state.status
    assert (regrown[added] == box).all()


def test_a_grow_of_another_object_over_the_others_keeps_the_additions(state):  # noqa: F811
    box, added = _added_box(state)
    seeds.set_grow_overwrite(state, True)
    other = objects.create_object(state, "other")
    _seed(state, other, (18, 35, 30))                    # beside the added paint, in the body
    grown = _grow(state)
    assert (grown[added] == box).all()


def test_the_addition_and_its_markers_are_one_undo_step(state):  # noqa: F811
    box, added = _added_box(state)
    n = int(added.sum())
    assert undo.undo(state)
    assert cuts.kept_counts(state.editor.seeds) == {} and not (_file(state)[added] == box).any()
    assert undo.redo(state)
    assert cuts.kept_counts(state.editor.seeds) == {box: n} and (_file(state)[added] == box).all()


def test_erasing_an_addition_makes_it_a_cut_and_markers_are_no_seeds(state):  # noqa: F811
    box, added = _added_box(state)
    ed = state.editor
    n_seeds = cuts.seed_count(ed.seeds)
    assert n_seeds == int(cuts.is_seed(ed.seeds).sum()) and not cuts.is_seed(ed.seeds[added]).any()
    tools.set_tool(state, "seeds")                      # erasing seeds and Clear seeds leave them
    seeds.set_seed_erase(state, True)
    tools.paint_stroke(state, [ADDED_AT[0]], plane_axis=2)
    seeds.set_seed_erase(state, False)
    seeds.clear_seeds(state)
    assert cuts.seed_count(ed.seeds) == 0
    assert cuts.kept_counts(ed.seeds) == {box: int(added.sum())}
    _erase(state, [ADDED_AT[1]], radius_mm=2.0)          # the user takes part of it back
    gone = added & (_file(state) == 0)
    assert gone.any()
    assert (ed.seeds[gone] == cuts.cut_marker(box)).all()      # now cut from the box
    assert cuts.kept_counts(ed.seeds) == {box: int((added & ~gone).sum())}


def test_another_objects_paint_over_an_addition_is_that_objects(state):  # noqa: F811
    box, added = _added_box(state)
    other = objects.create_object(state, "other")
    _paint(state, other, [ADDED_AT[2]], radius_mm=2.0)
    taken = added & (_file(state) == other)
    assert taken.any()
    assert not (state.editor.seeds[taken] == cuts.kept_marker(box)).any()
    _, grown = _regrow_box_with_a_new_object(state)
    assert (grown[taken] == other).all() and (grown[added & ~taken] == box).all()


def test_deleting_the_object_drops_its_markers_and_merging_moves_them(state):  # noqa: F811
    box, added = _added_box(state)
    other = objects.create_object(state, "other")
    _paint(state, other, [(36, 36, 12)], radius_mm=2.0)
    objects.merge_objects(state, [box, other], into=other)
    assert cuts.kept_counts(state.editor.seeds) == {other: int(added.sum())}
    assert undo.undo(state)
    objects.delete_object(state, box)
    assert cuts.kept_counts(state.editor.seeds) == {}


def test_a_saved_and_reopened_seg_nrrd_keeps_the_additions(state, tmp_path):  # noqa: F811
    import tagcast
    from tagcast.model.state import ViewerState
    from tagcast.viewer.actions import scene

    box, added = _added_box(state)
    _erase(state, [(20, 20, 20)])                        # a cut too: both records in one file
    n_cut = sum(cuts.cut_counts(state.editor.seeds).values())
    path = tmp_path / "added.seg.nrrd"
    files.save_labels_file(state, path)
    header = path.read_bytes()[:20000]
    assert b"TagcastSeedsFor:kept-for-" in header and b"box added" in header
    st = ViewerState()
    scene.load_scene(st, state.volume)
    open_file(st, path, "labels")
    assert cuts.kept_counts(es.editor(st).seeds) == {box: int(added.sum())}
    assert sum(cuts.cut_counts(es.editor(st).seeds).values()) == n_cut
    _, grown = _regrow_box_with_a_new_object(st)
    assert "re-grows box" in st.status
    assert (grown[added] == box).all()
    out = tagcast.grow(state.volume, tagcast.load_labels(str(path), like=state.volume))
    assert (out[added] == box).all()                     # tagcast.grow: they are the box's seeds


def test_an_autosave_restore_keeps_the_additions_and_the_offer_counts_them(state):  # noqa: F811
    box, added = _added_box(state)
    n = int(added.sum())
    autosave.Autosave().save_now(state)
    snap = autosave.find(state.volume)
    assert f"{n} voxels kept added)" in snap.describe()
    autosave.restore(state, snap)
    assert cuts.kept_counts(state.editor.seeds) == {box: n}
    _, grown = _regrow_box_with_a_new_object(state)
    assert (grown[added] == box).all()


def test_an_autosave_written_with_the_old_cut_codes_restores_its_cuts(state):  # noqa: F811
    """Snapshots written before the kept markers coded 'cut from V' as -1-V (no 'seed_codes'
    in the manifest): Restore reads them as the cuts they were."""
    import json

    box, cut = _accepted_box_object(state)[0], None
    _erase(state, [(20, 20, 20)])
    cut = cuts.is_cut(state.editor.seeds)
    autosave.Autosave().save_now(state)
    snap = autosave.find(state.volume)
    with np.load(snap.folder / "layers.npz") as z:
        arrays = dict(z)
    old = arrays["seeds"].copy()
    old[cut] = -1 - box                                  # the old code of "cut from box"
    arrays["seeds"] = old
    with open(snap.folder / "layers.npz", "wb") as fh:
        np.savez(fh, **arrays)
    info = json.loads((snap.folder / "manifest.json").read_text())
    info.pop("seed_codes", None)
    (snap.folder / "manifest.json").write_text(json.dumps(info))
    autosave.restore(state, autosave.find(state.volume))
    assert cuts.cut_counts(state.editor.seeds) == {box: int(cut.sum())}


def test_the_seeds_section_counts_the_added_voxels_apart(make_ui, monkeypatch):
    from tests.viewer.imgui_calls import calls_in_one_frame
    from tests.viewer.test_actions import synthetic_scene

    vol, _, _ = synthetic_scene()
    ui = make_ui((1100, 900), scene=(vol, None, None), tab="Edit")
    st = ui.state
    box, added = _added_box(st)
    tools.set_tool(st, "seeds")
    shown = [args[0] for args in calls_in_one_frame(ui, monkeypatch, "text_disabled")]
    n_seeds = cuts.seed_count(st.editor.seeds)
    assert f"{n_seeds} seed voxels, {int(added.sum())} voxels kept added since Accept" in shown, \
        [t for t in shown if "seed" in t]


def test_the_live_regrow_with_additions_equals_a_full_grow(state):  # noqa: F811
    from tests.viewer.test_live_regrow_exact import _settle

    box, added = _added_box(state)
    part = objects.create_object(state, "part")
    _seed(state, part, INSIDE_BOX)
    _grow(state)
    _seed(state, es.BACKGROUND_SEED, (14, 26, 30))       # a correction dab: the live re-grow
    _settle(state)
    vol = state.volume
    full = grow_preview.full_grow(state, SeedGrower(vol.data, spacing=tuple(vol.spacing)))
    shown = _file(state)
    np.testing.assert_array_equal(shown, full)
    assert (shown[added] == box).all()


def test_a_saved_and_reopened_scene_keeps_the_additions(tmp_path, monkeypatch):
    saved, again, box, added = saved_and_reopened_scene(tmp_path, monkeypatch, _added_box, "added")
    n = int(added.sum())
    assert f"{n} voxels kept added" in saved
    assert f"{n} voxels kept added" in again.status, again.status
    assert cuts.kept_counts(es.editor(again).seeds) == {box: n}
    _, grown = _regrow_box_with_a_new_object(again)
    assert "re-grows box" in again.status
    assert (grown[added] == box).all()


def test_tagcast_info_lists_the_additions(state, tmp_path, capsys):  # noqa: F811
    from tagcast.cli.main import main

    box, added = _added_box(state)
    path = tmp_path / "added.seg.nrrd"
    files.save_labels_file(state, path)
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert f"added to {box}: {int(added.sum())} voxels" in out, out


def test_on_the_real_ct_an_addition_stays_and_the_live_regrow_equals_grow(totalseg_dir):
    """The shared CT: three organs grown from strokes and accepted, the first's largest miss
    painted in (its truth voxels there), then a correction stroke for it and one more dab: the
    live re-grow settles on what a full Grow of the same seeds gives, voxel for voxel, and the
    painted voxels are the organ's."""
    import scipy.ndimage as ndi
    from tagcast.io import load_labels, load_volume
    from tagcast.model.state import ViewerState
    from tagcast.viewer.actions import scene

    from tests.viewer.test_live_regrow_exact import _grown_organs, _inside, _settle, _stroke

    vol = load_volume(str(totalseg_dir / "example_ct_sm.nii.gz"))
    truth = load_labels(str(totalseg_dir / "example_seg.nii.gz"), like=vol).original()
    st = ViewerState()
    scene.load_scene(st, vol)
    first = int(_grown_organs(st, truth, 3)[0])
    assert grow_preview.accept(st)
    before = st.labels.original().copy()
    miss, _ = ndi.label((truth == first) & (before != first))
    biggest = np.argmax(np.bincount(miss.ravel())[1:]) + 1
    z = int(np.argmax((miss == biggest).sum((0, 1))))
    pts = [tuple(int(x) for x in p) for p in np.argwhere(miss[:, :, z] == biggest)]
    _paint(st, first, [(i, j, z) for i, j in pts[::max(1, len(pts) // 8)]], radius_mm=3.0)
    added = (before != first) & (st.labels.original() == first)
    assert added.sum() > 10     # the paint adds to the organ (18 voxels with adaptive-walk)
    _stroke(st, first, _inside(truth, first, 1))       # a correction: the object re-grows
    grow_preview.start(st)
    _settle(st)
    _stroke(st, es.BACKGROUND_SEED, (5, 50, 15))        # one more dab: a live re-grow
    _settle(st)
    assert f"{int(added.sum())} voxels added to" in st.status, st.status
    shown = st.labels.original()
    assert np.array_equal(shown, grow_preview.full_grow(st, SeedGrower(vol.data,
                                                                       spacing=tuple(vol.spacing))))
    assert (shown[added] == first).all()
