"""Regression tests for the viewer-model defects of issue 14's stress test (pure, no GL).

Each test is one defect the stress test found: it failed before the fix with the raw exception
named in its docstring.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from tagcast.errors import TagcastError
from tagcast.model import slices
from tagcast.model.labels import labels_from_array
from tagcast.model.lut import LookupTable
from tagcast.model.state import History, ViewerState
from tagcast.viewer.actions import camera as camera_actions
from tagcast.viewer.actions import keys, render_settings, scene
from tagcast.viewer.actions import lut as lut_actions
from tagcast.viewer.actions import selection as selection_actions
from tagcast.viewer.actions import slices as slices_actions
from tagcast.viewer.actions import undo as undo_actions

from tests.viewer.test_actions import synthetic_scene
from tests.viewer.test_editor import state  # noqa: F401 - the synthetic scene, config in tmp_path


def _lut_snapshot(st: ViewerState) -> dict:
    return {v: replace(e) for v, e in st.lut.entries.items()}


def _undo_all(st: ViewerState) -> None:
    while undo_actions.undo(st):
        pass


# ---- undo-all is exact --------------------------------------------------------------------------
def test_editing_an_unknown_label_is_undone_with_its_entry(state):
    """set_visible(st, 99, True) left a LUT entry for 99 behind after undo-all."""
    before = _lut_snapshot(state)
    lut_actions.set_visible(state, 99, False)
    assert 99 in state.lut.entries and state.lut.entries[99].visible is False
    _undo_all(state)
    assert _lut_snapshot(state) == before


def test_a_rejected_edit_of_an_unknown_label_leaves_no_entry(state):
    """A set_colour(st, 98, bad) that raised still created the entry for 98 (state.entry)."""
    before = _lut_snapshot(state)
    with pytest.raises(TagcastError):
        lut_actions.set_colour(state, 98, (2.0, 0.0, 0.0))
    with pytest.raises(TagcastError):
        lut_actions.set_colour(state, 98, ("red", 0, 0))
    assert _lut_snapshot(state) == before and not state.history.can_undo


def test_undo_redo_across_a_label_replacement_keeps_entries_of_unknown_labels(state):
    """Undo + redo across a label replacement dropped or kept entries made outside the history."""
    lut_actions.set_visible(state, 99, False)
    after_edit = _lut_snapshot(state)
    new = labels_from_array(np.where(state.labels.original() == 7, 0, state.labels.original()),
                            affine=state.labels.affine, spacing=state.labels.spacing)
    scene.replace_labels(state, new)
    after_replace = _lut_snapshot(state)
    assert undo_actions.undo(state)
    assert _lut_snapshot(state) == after_edit
    assert undo_actions.redo(state)
    assert _lut_snapshot(state) == after_replace


@pytest.mark.parametrize("value", [0, 1.5, "3", None, True])
def test_label_zero_and_non_integers_are_a_clean_error(state, value):
    """Label 0 gave KeyError (state.entry) — the anonymous context has no row."""
    before = _lut_snapshot(state)
    for fn, args in ((lut_actions.set_visible, (False,)), (lut_actions.set_opacity, (0.5,)),
                     (lut_actions.rename, ("x",)), (lut_actions.set_mode, ("iso",)), (lut_actions.solo, ())):
        with pytest.raises(TagcastError):
            fn(state, value, *args)
    assert _lut_snapshot(state) == before


def test_reading_an_entry_does_not_store_it(state):
    e = state.entry(4242)
    assert e.value == 4242 and 4242 not in state.lut.entries


# ---- the 'c' key with a selection the volume lacks -----------------------------------------------
def test_selecting_a_label_the_volume_lacks_is_refused(state):
    with pytest.raises(TagcastError, match="no object with label 99"):
        selection_actions.select(state, 99)
    assert state.selection == set()


def test_key_c_ignores_selected_labels_that_vanished(state):
    """A selection holding a label the volume lacks, then 'c': TagcastError from labels.compact_of
    (which broke every later frame)."""
    state.selection = {1, 7}          # 1 is not in the labels (as after an outside edit)
    target = state.camera.target.copy()
    assert keys.key(state, "c")    # centres on 7, the present one
    assert not np.allclose(state.camera.target, target)
    state.selection = {99}
    assert keys.key(state, "c") is False
    assert camera_actions.object_anchor(state, 99) is None


# ---- transfer_function=None (the RenderSettings default) ---------------------------------------
def test_tf_point_actions_work_on_the_default_transfer_function():
    """add/set/remove_tf_point raised TypeError on transfer_function=None."""
    st = ViewerState()
    assert st.settings.transfer_function is None
    render_settings.add_tf_point(st, 0.5)
    assert len(st.settings.transfer_function) == 5
    st.settings = st.settings.replace(transfer_function=None)
    render_settings.set_tf_point(st, 0, (0.0, 1.0, 0.0, 0.0, 0.5))
    assert st.settings.transfer_function[0] == (0.0, 1.0, 0.0, 0.0, 0.5)
    st.settings = st.settings.replace(transfer_function=None)
    render_settings.remove_tf_point(st, -1)
    assert len(st.settings.transfer_function) == 3


def test_setting_transfer_function_none_with_a_volume_gives_its_ramp(state):
    lo, hi = state.volume.value_range()
    render_settings.set_setting(state, transfer_function=None)
    pts = state.settings.transfer_function
    assert pts[0][0] == lo and pts[-1][0] == hi


def test_frame_key_accepts_transfer_function_none():
    """_settings_key raised TypeError on every frame with the default settings."""
    from tagcast.model.render_settings import RenderSettings
    from tagcast.viewer.frame import _settings_key

    key = _settings_key(RenderSettings())
    assert dict(key)["transfer_function"] is None
    hash(key)


@pytest.mark.parametrize("index", [5, -6, 1.0, "0"])
def test_tf_point_index_out_of_range_is_a_clean_error(state, index):
    """IndexError from set_tf_point / remove_tf_point."""
    n = len(state.settings.transfer_function)
    assert n == 5 or n == 8
    index = index if not isinstance(index, int) else (index if index >= 0 else -n - 1)
    if isinstance(index, int) and index >= 0:
        index = n
    with pytest.raises(TagcastError):
        render_settings.set_tf_point(state, index, (0.0, 0.0, 0.0, 0.0, 0.0))
    with pytest.raises(TagcastError):
        render_settings.remove_tf_point(state, index)


# ---- out-of-range numbers ------------------------------------------------------------------------
def test_zoom_by_a_huge_or_infinite_number_of_steps(state):
    """zoom(1e4) raised OverflowError."""
    camera_actions.zoom(state, 1e4)
    assert state.camera.zoom == 50.0
    camera_actions.zoom(state, -1e300)
    assert state.camera.zoom == 0.05
    for bad in (float("inf"), float("nan"), "x"):
        with pytest.raises(TagcastError):
            camera_actions.zoom(state, bad)


def test_cursor_far_outside_the_volume_is_clamped(state):
    """set_cursor((2**70, 0, 0)) raised OverflowError."""
    slices_actions.set_cursor(state, (2**70, -(2**70), 1e300))
    shape = np.array(state.volume.data.shape)
    assert state.cursor.tolist() == [shape[0] - 1, 0, shape[2] - 1]
    for bad in ((1, 2), (np.nan, 0, 0), "abc"):
        with pytest.raises(TagcastError):
            slices_actions.set_cursor(state, bad)


def test_scroll_slice_with_unknown_view_or_infinite_steps(state):
    """KeyError for an unknown view, OverflowError for infinite steps."""
    with pytest.raises(TagcastError, match="unknown slice view"):
        slices_actions.scroll_slice(state, "oblique", 1)
    with pytest.raises(TagcastError):
        slices_actions.scroll_slice(state, "axial", float("inf"))
    slices_actions.scroll_slice(state, "axial", 10**30)
    assert state.cursor[2] == state.volume.data.shape[2] - 1


@pytest.mark.parametrize("view", ["oblique", "", None, 3])
def test_unknown_slice_view_names(state, view):
    """KeyError from slices.shape_of / compose."""
    with pytest.raises(TagcastError, match="unknown slice view"):
        slices_actions.slice_image(state, view)
    with pytest.raises(TagcastError):
        slices_actions.pick_slice(state, view, 0.5, 0.5)
    with pytest.raises(TagcastError):
        slices.shape_of((4, 4, 4), view)


@pytest.mark.parametrize("w, h", [(0, 100), (100, 0), (0, 0), (-5, 10)])
def test_project_into_an_empty_view_is_none(state, w, h):
    """ZeroDivisionError in the camera's projection matrix."""
    assert slices_actions.project(state, np.zeros(3), w, h) is None
    with pytest.raises(TagcastError):
        state.camera.projection_matrix(0.0)


@pytest.mark.parametrize("bins", [0, -3, 2.5, True, 10**9])
def test_histogram_bins_must_be_a_sane_positive_integer(state, bins):
    with pytest.raises(TagcastError, match="histogram bins"):
        render_settings.intensity_histogram(state.volume, bins)


def test_camera_and_window_level_refuse_non_finite_numbers(state):
    cam = (state.camera.azimuth, state.camera.elevation)
    for fn, args in ((camera_actions.orbit, (float("nan"), 0)), (camera_actions.pan, (0, float("inf"), 100)),
                     (slices_actions.set_window_level, (float("nan"), 0)),
                     (slices_actions.set_overlay, ()), (camera_actions.set_view, ("oblique",)),
                     (camera_actions.set_view, (["anterior"],))):
        kwargs = {"alpha": float("nan")} if fn is slices_actions.set_overlay else {}
        with pytest.raises(TagcastError):
            fn(state, *args, **kwargs)
    assert (state.camera.azimuth, state.camera.elevation) == cam


# ---- undo history bounded by bytes -------------------------------------------------------------
def test_label_history_is_bounded_by_bytes_and_says_so(state):
    """200 replacements at 96³ kept +292 MB: the history now drops old steps past max_bytes."""
    step_bytes = state.labels.ids.nbytes
    state.history = History(max_bytes=5 * step_bytes)
    base = state.labels.original()
    for n in range(12):
        lab = labels_from_array(np.where(base == 3, 3 + n + 1, base), affine=state.labels.affine,
                                spacing=state.labels.spacing)
        scene.replace_labels(state, lab, description=f"step {n}")
    assert state.history.nbytes() <= 5 * step_bytes + 4096 * History.LUT_ENTRY_BYTES
    assert 1 <= len(state.history.undo_stack) < 12
    assert state.history.dropped == 12 - len(state.history.undo_stack)
    assert "can no longer be undone" in state.status
    _undo_all(state)   # what is left still undoes in order
    assert state.history.undo_stack == []


def test_one_huge_step_stays_undoable():
    h = History(max_bytes=1)
    vol, labels, lut = synthetic_scene()
    from tagcast.model.state import Edit

    h.push(Edit("labels", "big", (labels, lut), (labels, LookupTable())))
    assert len(h.undo_stack) == 1 and h.dropped == 0
