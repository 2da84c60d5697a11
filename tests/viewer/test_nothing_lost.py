"""Nothing lost: closing with unsaved edits asks (Save / Discard / Cancel), the label and seed
layers are autosaved while there is unsaved work, and offered back when the volume is opened
again after a crash."""

import dataclasses
import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.io import load_labels
from tagcast.model.state import ViewerState
from tagcast.viewer import autosave
from tagcast.viewer.actions import scene
from tagcast.viewer.close_prompt import NothingLost, default_save_path
from tagcast.viewer.editor import objects, seeds, tools
from tagcast.viewer.editor import state as es

from tests.viewer.test_actions import synthetic_scene
from tests.viewer.test_editor import SIZE
from tests.waiting import HANG_S


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def _state():
    st = ViewerState()
    scene.load_scene(st, *synthetic_scene())
    return st


def _paint(st, value=7, ijk=(10, 10, 10)):
    tools.set_tool(st, "paint")
    es.set_value(st, value)
    tools.paint_stroke(st, [ijk], plane_axis=2)


def _seed(st, value, ijk=(30, 30, 24)):
    tools.set_tool(st, "seeds")
    seeds.set_seed_value(st, value)
    tools.paint_stroke(st, [ijk], plane_axis=2)


def test_an_opened_scene_is_clean_and_an_edit_is_unsaved():
    st = _state()
    assert not st.history.unsaved
    _paint(st)
    assert st.history.unsaved


def test_the_autosave_writes_after_the_interval_and_restores_labels_and_seeds():
    st = _state()
    clock = FakeClock()
    keeper = autosave.Autosave(interval_s=120, clock=clock)
    keeper.poll(st)                               # the volume is seen: nothing to offer
    assert keeper.offer is None
    _paint(st)
    _seed(st, es.BACKGROUND_SEED)
    clock.now = 119.0
    keeper.poll(st)
    assert keeper.written == 0                    # not yet
    clock.now = 121.0
    keeper.poll(st)
    keeper.join(HANG_S)
    assert keeper.written == 1
    labels_then = st.labels.original().copy()
    seeds_then = es.editor(st).seeds.copy()

    fresh = _state()                              # "after a crash": the same volume again
    later = autosave.Autosave(clock=clock)
    later.poll(fresh)
    assert later.offer is not None and later.offer.n_seed_voxels == int((seeds_then != 0).sum())
    autosave.restore(fresh, later.offer)
    assert np.array_equal(fresh.labels.original(), labels_then)
    assert np.array_equal(es.editor(fresh).seeds, seeds_then)
    assert fresh.history.unsaved                  # restored work is not in a file yet


def test_a_clean_close_removes_the_autosave_and_an_unclean_one_keeps_it():
    st = _state()
    guard = NothingLost(autosave.Autosave(interval_s=0, clock=FakeClock()))
    guard.poll(st)
    _paint(st)
    guard.closing(st)                             # closed with unsaved work (no prompt seen)
    assert autosave.find(st.volume) is not None
    guard.discard(st)
    guard.closing(st)
    assert autosave.find(st.volume) is None


def test_a_crash_snapshot_not_answered_yet_survives_a_clean_close():
    # a scripted 'tagcast view VOL --frames 2 --screenshot' (or a window closed while the offer
    # was up) ended cleanly and deleted the snapshot a crashed viewer had left for VOL
    crashed = _state()
    _paint(crashed)
    autosave.Autosave().save_now(crashed)
    st = _state()
    guard = NothingLost(autosave.Autosave(clock=FakeClock()))
    guard.poll(st)
    assert guard.autosave.offer is not None
    guard.closing(st)                             # nothing unsaved in this viewer
    assert autosave.find(st.volume) is not None
    unseen = NothingLost()                        # closed before its first frame
    unseen.closing(_state())
    assert autosave.find(st.volume) is not None
    again = NothingLost(autosave.Autosave(clock=FakeClock()))
    again.poll(st)
    again.restore(st)                             # restored, then saved elsewhere: clean end
    st.history.mark_saved()
    again.closing(st)
    assert autosave.find(st.volume) is None


def test_a_damaged_snapshot_is_not_offered(tmp_path):
    st = _state()
    autosave.Autosave().save_now(st)
    folder = autosave.root() / autosave.volume_key(st.volume)
    (folder / "manifest.json").write_text("{not json")
    assert autosave.find(st.volume) is None


def test_the_prompt_asks_only_with_unsaved_work_and_save_writes_the_labels(tmp_path):
    st = _state()
    guard = NothingLost()
    assert guard.may_close(st)                    # nothing edited: close at once
    _paint(st)
    assert not guard.may_close(st) and guard.asking
    out = tmp_path / "work.seg.nrrd"
    assert guard.save(st, str(out))
    assert st.quit_requested and guard.may_close(st)
    back = load_labels(str(out), like=st.volume)
    assert np.array_equal(back.original() == 7, st.labels.original() == 7)


def test_a_failed_save_keeps_the_prompt_open_with_the_reason(tmp_path):
    st = _state()
    guard = NothingLost()
    _paint(st)
    guard.may_close(st)
    existing = tmp_path / "taken.nii.gz"
    existing.write_bytes(b"not mine")
    assert not guard.save(st, str(existing))
    assert guard.asking and "already exists" in guard.message and not st.quit_requested
    assert existing.read_bytes() == b"not mine"


def test_the_proposed_name_never_replaces_a_file(tmp_path):
    st = _state()
    st.volume = dataclasses.replace(st.volume, path=str(tmp_path / "ct.nii.gz"))
    first = default_save_path(st)
    assert first == str(tmp_path / "ct-labels.seg.nrrd")
    open(first, "w").close()
    assert default_save_path(st) == str(tmp_path / "ct-labels-2.seg.nrrd")
    st.volume = dataclasses.replace(st.volume, path=str(tmp_path / "big.ome.zarr") + "/")
    assert default_save_path(st) == str(tmp_path / "big-labels.seg.nrrd")   # beside the folder


@pytest.fixture
def ui(gl_ctx, tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    from tagcast.viewer.headless_ui import HeadlessUI

    st = _state()
    h = HeadlessUI(st, SIZE, ctx=gl_ctx)
    h.frame()
    yield h
    h.release()


def test_closing_the_window_with_edits_asks_and_cancel_keeps_it_open(ui):
    st = ui.state
    objects.create_object(st, "new")
    _paint(st, value=8)
    st.quit_requested = True
    assert ui.step()                               # not closed: the prompt is up
    ui.frame()
    assert "unsaved:save" in ui.frame_ui.panel.rects
    ui.click_widget("unsaved:cancel")
    ui.frame()
    assert not ui.nothing_lost.asking and ui.step()
    st.quit_requested = True
    ui.step()
    ui.frame()
    ui.click_widget("unsaved:discard")
    ui.frame()
    assert not ui.step()                           # Discard: it closes


def test_typing_a_file_name_in_the_prompt_over_the_3d_view_reaches_the_field(ui):
    # the field lost the keyboard at each key (they became view keys) when the mouse was on
    # the part of the modal that lies over the 3D view
    st = ui.state
    _paint(st)
    st.quit_requested = True
    ui.step()
    ui.frame()
    x0, y0, x1, y1 = ui.frame_ui.panel.rects["unsaved:path"]
    view = ui.frame_ui.view3d_rect
    x = x0 + 10
    assert view.contains(x, (y0 + y1) / 2)        # the click lands where the 3D view is below
    ui.click(x, (y0 + y1) / 2)
    ui.key("end")
    ui.type_text("xyz", keys=True)
    ui.frame()
    ui.frame()
    assert ui.nothing_lost.path.endswith("xyz"), ui.nothing_lost.path


def test_opening_the_volume_again_offers_the_autosave_and_restore_brings_it_back(gl_ctx, tmp_path,
                                                                                  monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    from tagcast.viewer.headless_ui import HeadlessUI

    crashed = _state()
    _paint(crashed)
    autosave.Autosave().save_now(crashed)           # what the crashed viewer left behind
    st = _state()                                    # the same volume, opened again
    with HeadlessUI(st, SIZE, ctx=gl_ctx) as ui:
        ui.frame()
        ui.frame()
        assert "restore:restore" in ui.frame_ui.panel.rects
        ui.click_widget("restore:restore")
        ui.frame()
        assert np.array_equal(st.labels.original(), crashed.labels.original())
        assert "restored" in st.status


def test_a_scripted_screenshot_shows_no_restore_offer_and_keeps_the_snapshot(gl_ctx, tmp_path,
                                                                             monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    from tagcast.viewer.headless_ui import HeadlessUI

    crashed = _state()
    _paint(crashed)
    autosave.Autosave().save_now(crashed)
    st = _state()
    shot = tmp_path / "shot.png"
    with HeadlessUI(st, SIZE, ctx=gl_ctx) as ui:
        assert ui.run(frames=2, screenshot=str(shot)) == 0     # 'tagcast view VOL --frames 2 …'
        assert "restore:restore" not in ui.frame_ui.panel.rects
    assert shot.is_file() and autosave.find(st.volume) is not None


def test_opening_another_volume_over_unsaved_edits_keeps_them_in_the_autosave(tmp_path):
    # the File tab (or a drop) replaced the scene and the edits were gone without a word
    from tagcast.io import write_volume

    from tests.viewer.opening import open_file

    st = _state()
    _paint(st)
    edited = st.labels.original().copy()
    other = tmp_path / "other.nii.gz"
    write_volume(st.volume, str(other))
    first = st.volume
    open_file(st, other, "volume")
    assert st.volume is not first and "unsaved edits are kept" in st.status
    again = _state()                              # the first volume opened again
    keeper = autosave.Autosave(clock=FakeClock())
    keeper.poll(again)
    assert keeper.offer is not None
    autosave.restore(again, keeper.offer)
    assert np.array_equal(again.labels.original(), edited)
