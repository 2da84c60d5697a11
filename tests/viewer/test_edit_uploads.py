"""Deleting and merging objects, and the grow preview, upload only the box that changed — and
the 3D picture is the one a full upload gives."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.viewer.actions import scene
from tagcast.viewer.actions import undo as undo_actions
from tagcast.viewer.editor import grow_preview, objects, tools
from tagcast.viewer.editor import state as es

from tests.viewer.test_editor import (  # noqa: F401
    StandInGrower,
    _file,
    _seed,
    _share_colour,
    _snap,
    state,
    ui,
)
from tests.waiting import HANG_S

LIVER_BOX = (slice(8, 24), slice(10, 30), slice(10, 38))     # label 3 of synthetic_scene


def _ids_sent(ui):
    c = ui.frame_ui.renderer.upload_counts["ids"]
    return c["bytes"], c["calls"]


def _full_upload_picture(ui):
    """The 3D view after uploading volume and labels whole (what a fresh start would show)."""
    ui.frame_ui._uploaded = (None, None)
    ui.frame_ui._key3d = None
    ui.frame()
    return ui.frame_ui.view3d_pixels().copy()


def _box_voxels(box):
    return int(np.prod([s.stop - s.start for s in box]))


def test_delete_uploads_only_the_objects_box_and_draws_what_a_full_upload_draws(ui):
    st = ui.state
    ui.frame()
    assert _share_colour(ui.frame_ui.view3d_pixels(), (1.0, 0.0, 0.0)) > 0.01    # the red liver
    bytes0, calls0 = _ids_sent(ui)
    objects.delete_object(st, 3)
    ui.frame()
    bytes1, calls1 = _ids_sent(ui)
    assert (bytes1 - bytes0, calls1 - calls0) == (_box_voxels(LIVER_BOX), 1)   # uint8 IDs
    after = ui.frame_ui.view3d_pixels().copy()
    assert _share_colour(after, (1.0, 0.0, 0.0)) == 0 and _share_colour(after, (0.0, 1.0, 0.0)) > 0
    assert not (_file(st) == 3).any() and st.object_values() == [7]
    assert np.array_equal(after, _full_upload_picture(ui))


def test_merge_uploads_only_the_merged_objects_box(ui):
    st = ui.state
    ui.frame()
    before = _file(st).copy()
    bytes0, _ = _ids_sent(ui)
    objects.merge_objects(st, [3, 7])
    ui.frame()
    ball = np.argwhere(before == 7)
    box = tuple(slice(int(a), int(b) + 1) for a, b in zip(ball.min(0), ball.max(0)))
    assert _ids_sent(ui)[0] - bytes0 == _box_voxels(box)       # only 7's voxels changed
    assert st.object_values() == [3] and (_file(st) == 3).sum() == np.isin(before, [3, 7]).sum()
    assert np.array_equal(ui.frame_ui.view3d_pixels(), _full_upload_picture(ui))
    # undo brings the ball back in green with a region upload too
    bytes1, _ = _ids_sent(ui)
    undo_actions.undo(st)
    ui.frame()
    assert _ids_sent(ui)[0] - bytes1 == _box_voxels(box)
    assert (_file(st) == before).all() and st.object_values() == [3, 7]
    assert np.array_equal(ui.frame_ui.view3d_pixels(), _full_upload_picture(ui))


def test_a_deleted_value_is_no_object_until_it_is_painted_again(state):
    objects.delete_object(state, 3)
    assert state.object_values() == [7] and 3 in state.labels.values       # a slot, unlisted
    with pytest.raises(Exception, match="no object with label 3"):
        objects.delete_object(state, 3)
    snaps = [_snap(state)]
    tools.set_tool(state, "paint")
    es.set_value(state, 3)
    tools.paint_stroke(state, [(30, 10, 10)])
    assert state.object_values() == [3, 7] and (_file(state) == 3).sum() > 0
    snaps.append(_snap(state))
    undo_actions.undo(state)
    assert state.object_values() == snaps[0][1] and (_file(state) == snaps[0][0]).all()
    undo_actions.redo(state)
    assert state.object_values() == snaps[1][1] and (_file(state) == snaps[1][0]).all()


def test_unused_slots_make_room_before_the_ids_widen(state):
    from tagcast.model.labels import labels_from_array

    lab = np.zeros((48, 48, 48), np.uint16)
    lab.reshape(-1)[: 255 * 10] = np.repeat(np.arange(1, 256), 10)      # 255 objects: uint8 full
    scene.replace_labels(state, labels_from_array(lab, affine=state.volume.affine,
                                                    spacing=state.volume.spacing))
    before = _snap(state)
    objects.delete_object(state, 10)
    v = objects.create_object(state)
    assert state.labels.ids.dtype == np.uint8 and 10 not in state.labels.values
    assert v in state.object_values() and 10 not in state.object_values()
    after = _snap(state)
    undo_actions.undo(state)
    undo_actions.undo(state)
    assert (_file(state) == before[0]).all() and state.object_values() == before[1]
    undo_actions.redo(state)
    undo_actions.redo(state)
    assert (_file(state) == after[0]).all() and state.object_values() == after[1]


def _grow(st):
    job = grow_preview.start(st, factory=StandInGrower)
    assert job.wait(HANG_S)
    assert grow_preview.poll(st)


def _changed_box(a, b):
    idx = np.argwhere(a != b)
    return tuple(slice(int(lo), int(hi) + 1) for lo, hi in zip(idx.min(0), idx.max(0)))


def test_the_grow_preview_and_discard_upload_only_the_box_that_changed(ui):
    st = ui.state
    ui.frame()
    base = _file(st).copy()
    _seed(st, 7, (30, 30, 24))
    _seed(st, es.BACKGROUND_SEED, (24, 24, 44))
    _seed(st, es.BACKGROUND_SEED, (24, 24, 4))
    bytes0, calls0 = _ids_sent(ui)
    _grow(st)
    ui.frame()
    grown = _file(st).copy()
    box = _changed_box(base, grown)
    assert _box_voxels(box) < base.size                          # not the whole volume
    assert _ids_sent(ui) == (bytes0 + _box_voxels(box), calls0 + 1)
    assert np.array_equal(ui.frame_ui.view3d_pixels(), _full_upload_picture(ui))
    # a re-grow after one more stroke uploads only where the new preview differs from the last
    _seed(st, 3, (16, 20, 20))
    bytes1, _ = _ids_sent(ui)
    _grow(st)
    ui.frame()
    regrown = _file(st).copy()
    assert _ids_sent(ui)[0] - bytes1 == _box_voxels(_changed_box(grown, regrown))
    assert np.array_equal(ui.frame_ui.view3d_pixels(), _full_upload_picture(ui))
    bytes2, _ = _ids_sent(ui)
    assert grow_preview.discard(st)
    ui.frame()
    assert (_file(st) == base).all()
    assert _ids_sent(ui)[0] - bytes2 == _box_voxels(_changed_box(regrown, base))
    assert np.array_equal(ui.frame_ui.view3d_pixels(), _full_upload_picture(ui))


def test_accept_is_a_region_step_that_undoes_and_redoes_exactly(ui):
    st = ui.state
    base = _snap(st)
    objects.create_object(st, "new")             # an empty object the grow fills
    new = st.editor.value
    _seed(st, new, (16, 40, 24))
    _grow(st)
    grown = _snap(st)
    assert new in grown[1] and (grown[0] == new).sum() > 0
    bytes0, _ = _ids_sent(ui)
    assert grow_preview.accept(st)
    ui.frame()
    assert _ids_sent(ui)[0] - bytes0 == _box_voxels(_changed_box(base[0], grown[0]))  # the grow's
    edit = st.history.undo_stack[-1]
    assert edit.kind == "region" and edit.before.block.size < base[0].size
    bytes1, _ = _ids_sent(ui)
    undo_actions.undo(st)
    ui.frame()
    assert (_file(st) == base[0]).all() and new in st.object_values()   # the create stays
    assert _ids_sent(ui)[0] - bytes1 == _box_voxels(_changed_box(base[0], grown[0]))
    undo_actions.redo(st)
    ui.frame()
    assert (_file(st) == grown[0]).all() and st.object_values() == grown[1]
    assert np.array_equal(ui.frame_ui.view3d_pixels(), _full_upload_picture(ui))


def test_delete_and_merge_wait_for_the_preview(state):
    _seed(state, 7, (30, 30, 24))
    _grow(state)
    for fn, arg in ((objects.delete_object, 3), (objects.merge_objects, [3, 7])):
        with pytest.raises(Exception, match="grow preview first"):
            fn(state, arg)


def test_edit_upload_bench_runs(capsys, gl_ctx):
    from benchmarks.edit_upload_bench import main

    assert main(["--n", "32"]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line.split() for line in out.splitlines()[2:]}
    assert set(rows) == {"delete", "merge", "re-grow"}
    for cells in rows.values():            # fewer ID bytes now than the whole texture before
        assert int(cells[2].replace(",", "")) < int(cells[4].replace(",", "")) == 32 ** 3


def test_labels_opened_over_a_preview_come_back_unpreviewed_through_undo_redo(state):
    """The preview is written into the shown labels in place; labels replaced under it (a file
    opened) must not keep the preview when undo/redo brings them back."""
    from tagcast.model.labels import labels_from_array

    shown = state.labels
    base = _file(state).copy()
    _seed(state, 7, (30, 30, 24))
    _grow(state)
    assert not (_file(state) == base).all()
    other = labels_from_array(np.zeros_like(base), affine=state.volume.affine,
                              spacing=state.volume.spacing)
    scene.replace_labels(state, other, state.lut)
    grow_preview.poll(state)                     # the frame's poll drops the preview
    assert not grow_preview.active(state) and "dropped" in state.status
    undo_actions.undo(state)                          # the labels from before the file came back
    assert state.labels is shown and (_file(state) == base).all()
