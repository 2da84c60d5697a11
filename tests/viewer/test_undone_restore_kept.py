"""A close never deletes an autosave whose work is in no file: after a crash, **Restore**, then
**Ctrl+Z** of the Restore, the work is as opened (nothing unsaved, no prompt) — and the close
used to delete the crash snapshot, so the restored edits were gone although the user had only
undone them (docs/walk-session7.md, "Left as found").  Now the snapshot stays, is offered again
at the next opening, and says how it was kept."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
from tagcast.viewer import autosave
from tagcast.viewer.actions import undo
from tagcast.viewer.close_prompt import NothingLost
from tagcast.viewer.editor import state as es

from tests.viewer.test_nothing_lost import FakeClock, _paint, _seed, _state


def _crash_snapshot():
    """A viewer that painted and seeded, autosaved, and was killed: its labels and seeds."""
    crashed = _state()
    _paint(crashed, 7, (10, 10, 10))
    _seed(crashed, es.BACKGROUND_SEED, (6, 40, 24))
    autosave.Autosave().save_now(crashed)
    return crashed.labels.original().copy(), es.editor(crashed).seeds.copy()


def _restored_viewer():
    st = _state()
    guard = NothingLost(autosave.Autosave(clock=FakeClock()))
    guard.poll(st)
    assert guard.autosave.offer is not None
    guard.restore(st)
    return st, guard


def test_undoing_a_restore_and_closing_keeps_the_autosave_to_offer_again():
    labels, seeds = _crash_snapshot()
    st, guard = _restored_viewer()
    assert undo.undo(st)
    assert not st.history.unsaved                 # as opened: the close does not ask
    assert guard.may_close(st)
    guard.closing(st)

    again = NothingLost(autosave.Autosave(clock=FakeClock()))
    fresh = _state()
    again.poll(fresh)
    offer = again.autosave.offer
    assert offer is not None                      # the restored edits are offered again
    assert "Restore was undone" in offer.how_kept()
    again.restore(fresh)
    assert np.array_equal(fresh.labels.original(), labels)
    assert np.array_equal(es.editor(fresh).seeds, seeds)


def test_redoing_the_restore_and_saving_it_removes_the_autosave(tmp_path):
    _crash_snapshot()
    st, guard = _restored_viewer()
    assert undo.undo(st) and undo.redo(st)
    assert not guard.may_close(st)                # the restored work is unsaved again: it asks
    assert guard.save(st, str(tmp_path / "work.seg.nrrd"))
    guard.closing(st)
    assert (tmp_path / "work.seg.nrrd").is_file()
    assert autosave.find(st.volume) is None       # saved elsewhere: the snapshot goes


def test_a_restore_kept_in_the_history_and_saved_is_removed_at_close():
    _crash_snapshot()
    st, guard = _restored_viewer()
    _paint(st, 7, (20, 20, 20))                   # more work on the restored edits
    undo.undo(st)                                 # that one undone: the Restore stays
    st.history.mark_saved()                       # saved from the File tab
    guard.closing(st)
    assert autosave.find(st.volume) is None
