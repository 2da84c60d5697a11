"""ViewerState and its undo history and recent-files list (pure, no GL)."""

import json

import numpy as np
import pytest
from tagcast.model.lut import LutEntry
from tagcast.model.state import Edit, History, RecentFiles, ViewerState, config_dir
from tagcast.viewer.actions import camera, scene

from tests.viewer.test_actions import synthetic_scene


def _lut_edit(v, before, after, key=None):
    return Edit("lut", "t", {v: before}, {v: after}, key)


def test_history_merges_a_slider_drag_into_one_step_until_sealed():
    h = History()
    a, b, c = (LutEntry(1, rgba=(x, 0, 0, 1)) for x in (0.1, 0.2, 0.3))
    h.push(_lut_edit(1, a, b, key=("rgba", 1)))
    h.push(_lut_edit(1, b, c, key=("rgba", 1)))
    assert len(h.undo_stack) == 1
    assert h.undo_stack[0].before[1] == a and h.undo_stack[0].after[1] == c
    h.seal()
    h.push(_lut_edit(1, c, a, key=("rgba", 1)))
    assert len(h.undo_stack) == 2


def test_history_never_merges_different_keys_and_push_clears_redo():
    h = History()
    e = LutEntry(1)
    h.push(_lut_edit(1, e, e, key=("rgba", 1)))
    h.push(_lut_edit(1, e, e, key=("name", 1)))
    assert len(h.undo_stack) == 2
    h.redo_stack.append(h.undo_stack.pop())
    h.push(_lut_edit(1, e, e))
    assert not h.can_redo


def test_history_is_bounded():
    h = History(limit=3)
    for _ in range(5):
        h.push(_lut_edit(1, LutEntry(1), LutEntry(1)))
    assert len(h.undo_stack) == 3


def test_object_stats_counts_and_millilitres():
    state = ViewerState()
    vol, labels, lut = synthetic_scene()
    scene.load_scene(state, vol, labels, lut)
    stats = state.object_stats()
    c = labels.compact_of(7)
    assert stats.counts[c] == np.count_nonzero(labels.original() == 7)
    assert stats.ml[c] == pytest.approx(stats.counts[c] * 2.0 * 2.0 * 3.0 / 1000)


def test_effective_settings_reduce_resolution_only_while_dragging():
    state = ViewerState()
    scene.load_scene(state, *synthetic_scene())
    full = state.effective_settings()
    assert (full.resolution_scale, full.step, full.shading) == (1.0, 1.0, True)
    camera.begin_drag(state)
    drag = state.effective_settings()
    assert drag.resolution_scale == state.drag_scale < 1.0
    assert drag.step == state.drag_step > 1.0 and drag.shading is False
    assert state.settings.resolution_scale == 1.0          # the user's settings are untouched
    camera.end_drag(state)
    assert state.effective_settings() == full


def test_without_labels_the_3d_view_uses_the_baseline_mode():
    state = ViewerState()
    vol, _, _ = synthetic_scene()
    scene.load_scene(state, vol)
    assert state.settings.mode == "snap" and state.effective_settings().mode == "baseline"


def test_recent_files_round_trip_and_survive_a_corrupt_file(tmp_path):
    rf = RecentFiles(tmp_path / "cfg" / "recent.json", limit=3)
    assert rf.load() == []
    for name in ("a", "b", "c", "a", "d"):
        rf.add(str(tmp_path / name))
    assert [p.rsplit("/", 1)[1] for p in rf.load()] == ["d", "a", "c"]
    (tmp_path / "cfg" / "recent.json").write_text("{not json")
    assert rf.load() == []


def test_config_dir_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    assert config_dir() == tmp_path / "tagcast"
    RecentFiles().add("/x/y.nii")
    assert json.loads((tmp_path / "tagcast" / "recent.json").read_text())["recent"] == ["/x/y.nii"]


def test_unsaved_work_follows_the_undo_history():
    from tagcast.model.state import Edit, History

    h = History()
    assert not h.unsaved                              # nothing recorded yet
    h.push(Edit("lut", "alpha", {1: None}, {1: None}))
    assert h.unsaved
    h.mark_saved()
    assert not h.unsaved
    h.push(Edit("lut", "colour", {1: None}, {1: None}))
    assert h.unsaved
    h.redo_stack.append(h.undo_stack.pop())          # what an undo does to the stacks
    assert not h.unsaved                              # back at the saved step
    h.undo_stack.append(h.redo_stack.pop())
    assert h.unsaved
    h.clear()                                         # a new scene starts clean
    assert not h.unsaved


def test_empty_labels_show_the_scan_until_an_object_has_voxels():
    """The editor's first object is empty: the tagged modes would draw nothing (a black 3D
    view), so the frame keeps the intensity picture until some voxel is labelled."""
    from tagcast.model.labels import LabelVolume

    state = ViewerState()
    state.settings = state.settings.replace(mode="membership")
    state.labels = LabelVolume(ids=np.zeros((4, 4, 4), np.uint8), values=np.array([0, 5]),
                               affine=np.eye(4), spacing=(1.0, 1.0, 1.0))
    state.labels_changed(None)
    assert state.effective_settings().mode == "baseline"
    state.labels.ids[1, 2, 3] = 1
    state.labels_changed(None)
    assert state.effective_settings().mode == "membership"
