"""Deleting and merging objects, and the grow preview, upload only the box that changed — and
the 3D picture is the one a full upload gives."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.viewer import actions, editing, grow_preview

from tests.viewer.test_editor import (StandInGrower, _file, _seed, _share_colour, _snap,  # noqa: F401
                                     state, ui)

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
    editing.delete_object(st, 3)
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
    editing.merge_objects(st, [3, 7])
    ui.frame()
    ball = np.argwhere(before == 7)
    box = tuple(slice(int(a), int(b) + 1) for a, b in zip(ball.min(0), ball.max(0)))
    assert _ids_sent(ui)[0] - bytes0 == _box_voxels(box)       # only 7's voxels changed
    assert st.object_values() == [3] and (_file(st) == 3).sum() == np.isin(before, [3, 7]).sum()
    assert np.array_equal(ui.frame_ui.view3d_pixels(), _full_upload_picture(ui))
    # undo brings the ball back in green with a region upload too
    bytes1, _ = _ids_sent(ui)
    actions.undo(st)
    ui.frame()
    assert _ids_sent(ui)[0] - bytes1 == _box_voxels(box)
    assert (_file(st) == before).all() and st.object_values() == [3, 7]
    assert np.array_equal(ui.frame_ui.view3d_pixels(), _full_upload_picture(ui))


def test_a_deleted_value_is_no_object_until_it_is_painted_again(state):
    editing.delete_object(state, 3)
    assert state.object_values() == [7] and 3 in state.labels.values       # a slot, unlisted
    with pytest.raises(Exception, match="no object with label 3"):
        editing.delete_object(state, 3)
    snaps = [_snap(state)]
    editing.set_tool(state, "paint")
    editing.set_value(state, 3)
    editing.paint_stroke(state, [(30, 10, 10)])
    assert state.object_values() == [3, 7] and (_file(state) == 3).sum() > 0
    snaps.append(_snap(state))
    actions.undo(state)
    assert state.object_values() == snaps[0][1] and (_file(state) == snaps[0][0]).all()
    actions.redo(state)
    assert state.object_values() == snaps[1][1] and (_file(state) == snaps[1][0]).all()


def test_unused_slots_make_room_before_the_ids_widen(state):
    from tagcast.model.labels import labels_from_array

    lab = np.zeros((48, 48, 48), np.uint16)
    lab.reshape(-1)[: 255 * 10] = np.repeat(np.arange(1, 256), 10)      # 255 objects: uint8 full
    actions.replace_labels(state, labels_from_array(lab, affine=state.volume.affine,
                                                    spacing=state.volume.spacing))
    before = _snap(state)
    editing.delete_object(state, 10)
    v = editing.create_object(state)
    assert state.labels.ids.dtype == np.uint8 and 10 not in state.labels.values
    assert v in state.object_values() and 10 not in state.object_values()
    after = _snap(state)
    actions.undo(state)
    actions.undo(state)
    assert (_file(state) == before[0]).all() and state.object_values() == before[1]
    actions.redo(state)
    actions.redo(state)
    assert (_file(state) == after[0]).all() and state.object_values() == after[1]
