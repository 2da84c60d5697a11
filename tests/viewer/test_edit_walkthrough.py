"""The Edit tab as a clinician uses it, through the headless UI: New objects, seeds drawn in
the axial view, Grow → preview → Accept, islands, merge, undo/redo across all of it, Save as
``.seg.nrrd`` and open it again — and what the tab says or refuses on the way."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
from tagcast.viewer.actions import lut, scene, slices
from tagcast.viewer.editor import grow_preview, objects, seeds
from tagcast.viewer.editor import state as es

from tests.viewer.test_editor import (  # noqa: F401
    StandInGrower,
    _file,
    _seed,
    _slice_xy,
    _two_piece_scene,
    ui,
)
from tests.waiting import HANG_S


def _preview(ui):
    st = ui.state
    _seed(st, 7, (30, 30, 24))
    ui.click_widget("edit:grow")
    assert st.editor.job.wait(HANG_S)
    ui.frame()
    assert grow_preview.active(st)


def test_object_and_islands_buttons_are_disabled_during_the_preview(ui):
    """Clicking them would only give an error box; the tab says what to do instead."""
    st = ui.state
    _preview(ui)
    es.set_value(st, 3)
    st.selection = {3, 7}
    before = _file(st).copy()
    for name in ("edit:delete", "edit:merge", "edit:split", "edit:keep_largest",
                 "edit:remove_small"):
        ui.click_widget(name)
        assert st.error is None, name
    assert (_file(st) == before).all() and st.object_values() == [3, 7]
    assert "edit:preview_hint" in ui.frame_ui.panel.rects      # the line saying why
    ui.click_widget("edit:discard")
    ui.frame()
    assert not grow_preview.active(st) and "edit:preview_hint" not in ui.frame_ui.panel.rects


def test_islands_buttons_say_what_they_did(ui):
    st = ui.state
    _two_piece_scene(st)
    es.set_value(st, 7)                   # the ball: one piece
    steps = len(st.history.undo_stack)
    ui.click_widget("edit:keep_largest")
    assert st.status == "lesion: one piece, nothing removed"
    assert len(st.history.undo_stack) == steps                 # and no empty undo step
    es.set_value(st, 3)
    st.editor.min_voxels = 10
    ui.click_widget("edit:remove_small")
    assert st.status == "liver: removed 1 piece under 10 voxels (1 voxel)"
    ui.click_widget("edit:keep_largest")
    assert st.status == "liver: kept the largest piece, removed 1 piece (64 voxels)"


def test_delete_and_merge_say_what_they_did(ui):
    st = ui.state
    objects.create_object(st, "cyst")
    st.selection = {3, 7}
    ui.click_widget("edit:merge")
    assert st.status == "merged 3, 7 into 3: liver"
    es.set_value(st, 8)
    ui.click_widget("edit:delete")
    assert st.status == "deleted 8: cyst (Ctrl+Z undoes)" and st.object_values() == [3]


def _stroke(ui, ijk_a, ijk_b):
    slices.set_cursor(ui.state, ijk_a)
    ui.frame()
    x0, y0 = _slice_xy(ui, "axial", ijk_a)
    x1, y1 = _slice_xy(ui, "axial", ijk_b)
    ui.drag(x0, y0, x1, y1, steps=3)


def test_the_whole_edit_tab_on_the_shared_ct(gl_ctx, totalseg_dir, tmp_path, monkeypatch):
    """Two organs from a stroke each on the real CT with the real grower, then every tool, undo
    and redo of all of it, and a .seg.nrrd that keeps an empty object (as Slicer does)."""
    import slicerio
    from tagcast.io import load_labels, load_volume
    from tagcast.model.state import ViewerState
    from tagcast.viewer.headless_ui import HeadlessUI

    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    vol = load_volume(totalseg_dir / "example_ct_sm.nii.gz")
    truth = load_labels(totalseg_dir / "example_seg.nii.gz", like=vol).original()
    st = ViewerState()
    scene.load_scene(st, vol)
    ui = HeadlessUI(st, (1100, 720), ctx=gl_ctx)
    try:
        ui.frame_ui.panel.tab = "Edit"
        ui.frame()
        organs = {}
        for organ in (5, 1):                               # liver, spleen
            ui.click_widget("edit:new")
            organs[organ] = st.editor.value
        ui.click_widget("edit:tool:seeds")
        es.set_brush(st, radius_mm=4.5)
        for organ, value in organs.items():
            seeds.set_seed_value(st, value)
            m = truth == organ
            z = int(np.median(np.nonzero(m.any(axis=(0, 1)))[0]))
            i, j = np.argwhere(m[:, :, z]).mean(axis=0).astype(int)
            _stroke(ui, (i - 2, j, z), (i + 2, j, z))
        seeds.set_seed_value(st, es.BACKGROUND_SEED)
        body = vol.data > -500
        for z in (5, 15, 25):                              # soft tissue far from both organs
            far = body[:, :, z] & ~np.isin(truth[:, :, z], [1, 5])
            i, j = np.argwhere(far)[len(np.argwhere(far)) // 2]
            _stroke(ui, (i, j, z), (i, j + 1, z))
        assert st.editor.seeds.any() and st.labels is not None and not st.labels.ids.any()
        ui.click_widget("edit:grow")
        assert st.editor.job.wait(HANG_S), "the grow did not finish"
        ui.frame()
        assert grow_preview.active(st), st.error
        ui.click_widget("edit:accept")
        grown = _file(st).copy()
        for organ, value in organs.items():
            assert (grown == value).sum() > 100, f"organ {organ} did not grow"
        # a correction with the brush: erase a bit of the liver on one slice, paint it back
        es.set_value(st, organs[5])
        m = _file(st) == organs[5]
        z = int(np.median(np.nonzero(m.any(axis=(0, 1)))[0]))
        i, j = np.argwhere(m[:, :, z]).mean(axis=0).astype(int)
        grown_liver = int(m.sum())
        ui.click_widget("edit:tool:erase")
        _stroke(ui, (i, j - 3, z), (i, j + 3, z))
        assert st.history.undo_stack[-1].description == "erase"
        assert not _file(st)[i, j - 3:j + 4, z].any()
        ui.click_widget("edit:tool:paint")
        _stroke(ui, (i, j - 3, z), (i, j + 3, z))
        assert st.history.undo_stack[-1].description == "paint"
        assert (_file(st)[i, j - 3:j + 4, z] == organs[5]).all()
        assert (_file(st) == organs[5]).sum() >= grown_liver - 200
        ui.click_widget("edit:keep_largest")
        assert st.status.startswith("object ")              # said what it did
        st.selection = set(organs.values())
        ui.click_widget("edit:merge")
        ui.click_widget("edit:new")                         # an empty object, kept in the file
        empty = st.editor.value
        lut.rename(st, empty, "to do", merge=False)
        final = (_file(st).copy(), list(st.object_values()))
        n = len(st.history.undo_stack)
        for _ in range(n):
            ui.click_widget("undo")
        assert not st.labels.ids.any() and st.object_values() == []
        for _ in range(n):
            ui.click_widget("redo")
        assert (_file(st) == final[0]).all() and st.object_values() == final[1]
        out = tmp_path / "organs.seg.nrrd"
        ui.frame_ui.panel.paths["save_labels"] = str(out)
        ui.click_widget("edit:save")
        assert out.exists(), st.error
    finally:
        ui.release()
    back = load_labels(out, like=vol)
    assert back.values.tolist() == [0] + final[1]
    np.testing.assert_array_equal(back.original(), final[0])
    seg = slicerio.read_segmentation(str(out))
    objects = [s for s in seg["segments"] if "TagcastSeedsFor" not in str(s.get("tags", ""))]
    names = {s["labelValue"]: s["name"] for s in objects}
    assert names[empty] == "to do" and len(names) == 2
    seed_names = [s["name"] for s in seg["segments"] if s not in objects]   # the seeds came along
    assert any(name.endswith("seeds") for name in seed_names)
    # with the record of the correction: the liver painted back after its Accept is kept added
    assert all(name.endswith(("seeds", "cuts", "added")) for name in seed_names), seed_names
    assert "object 1 added" in seed_names, seed_names


def test_merge_the_object_into_another_from_the_edit_tab(ui):
    """No trip to the Objects tab to select rows: choose the target here and merge."""
    st = ui.state
    before = _file(st).copy()
    es.set_value(st, 7)                          # the lesion ...
    tab = ui.frame_ui.panel.tabs["Edit"]
    ui.frame()
    assert "edit:merge_target" in ui.frame_ui.panel.rects
    tab.merge_target = 3                              # ... into the liver (as the combo sets it)
    ui.click_widget("edit:merge_into")
    assert st.object_values() == [3] and (_file(st) == 3).sum() == np.isin(before, [3, 7]).sum()
    assert st.editor.value == 3 and st.status == "merged 3, 7 into 3: liver"
    ui.click_widget("undo")
    assert (_file(st) == before).all() and st.object_values() == [3, 7]
