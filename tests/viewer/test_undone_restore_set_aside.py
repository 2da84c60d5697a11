"""Nothing lost after Restore → Ctrl+Z → new edits: the next autosave (periodic, or the one a
close without saving writes) went into the volume's one snapshot folder and replaced the
restored work the user had only undone — in no file, and now in no snapshot either.  Now that
snapshot is set aside first and kept as its own; the next opening offers the newest work, says
that another autosave waits and what it holds, and Discard of the first offers the other."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
from tagcast.viewer import autosave
from tagcast.viewer.actions import undo
from tagcast.viewer.close_prompt import NothingLost
from tagcast.viewer.editor import state as es

from tests.viewer.test_nothing_lost import FakeClock, _paint, _seed, _state
from tests.viewer.test_undone_restore_kept import _crash_snapshot, _restored_viewer
from tests.waiting import HANG_S


def _undo_restore_then_edit(clock_step=200.0):
    """Crash snapshot A restored, the Restore undone, a new edit B, then the periodic autosave:
    (viewer, guard, A's labels, A's seeds, B's labels)."""
    labels_a, seeds_a = _crash_snapshot()
    st, guard = _restored_viewer()
    assert undo.undo(st)
    _paint(st, 3, (30, 30, 30))                  # new work on the volume as opened
    guard.autosave.clock.now += clock_step
    guard.poll(st)                               # the periodic snapshot of B
    guard.autosave.join(HANG_S)
    assert guard.autosave.written == 1
    return st, guard, labels_a, seeds_a, st.labels.original().copy()


def test_the_periodic_autosave_after_an_undone_restore_keeps_the_restored_work():
    st, guard, labels_a, seeds_a, labels_b = _undo_restore_then_edit()
    found = autosave.find_all(st.volume)
    assert len(found) == 2                       # was: 1 — B had replaced A
    newest, kept = found
    assert newest.n_seed_voxels == 0 and kept.n_seed_voxels > 0     # B painted, A seeded too
    with np.load(kept.folder / "layers.npz") as z:
        restored = z["values"][z["ids"]]
        assert np.array_equal(restored, labels_a) and np.array_equal(z["seeds"], seeds_a)
    assert "Restore was undone and other edits were made" in kept.how_kept()


def offer_seeds(guard):
    return guard.autosave.waiting[0].n_seed_voxels


def test_the_next_opening_offers_the_newest_then_the_set_aside_work():
    st, guard, labels_a, seeds_a, labels_b = _undo_restore_then_edit()
    # the viewer is killed here (no close): both snapshots stay
    again = NothingLost(autosave.Autosave(clock=FakeClock()))
    fresh = _state()
    again.poll(fresh)
    offer = again.autosave.offer
    assert offer is not None and len(again.autosave.waiting) == 1
    line = again.waiting_line()
    assert line.startswith("1 more autosave of this volume waits: unsaved edits from "), line
    assert f"(2 objects, {offer_seeds(again)} seed voxel" in line and "Discard this one to see it" in line
    assert "restored once and then undone" in line
    again.drop_offer(fresh)                       # B discarded: A is offered now
    offer = again.autosave.offer
    assert offer is not None and again.autosave.waiting == []
    assert "Restore was undone" in offer.how_kept()
    again.restore(fresh)
    assert np.array_equal(fresh.labels.original(), labels_a)
    assert np.array_equal(es.editor(fresh).seeds, seeds_a)
    assert fresh.history.unsaved
    fresh.history.mark_saved()                    # saved: a clean close removes it
    again.closing(fresh)
    assert autosave.find_all(fresh.volume) == []


def test_restoring_the_newest_keeps_the_other_for_the_next_opening():
    st, guard, labels_a, seeds_a, labels_b = _undo_restore_then_edit()
    again = NothingLost(autosave.Autosave(clock=FakeClock()))
    fresh = _state()
    again.poll(fresh)
    again.restore(fresh)
    assert np.array_equal(fresh.labels.original(), labels_b)
    assert "1 more autosave of this volume is kept" in fresh.status, fresh.status
    fresh.history.mark_saved()
    again.closing(fresh)
    left = autosave.find_all(fresh.volume)
    assert len(left) == 1 and "Restore was undone" in left[0].how_kept()


def test_a_close_without_saving_after_an_undone_restore_keeps_both():
    labels_a, seeds_a = _crash_snapshot()
    st, guard = _restored_viewer()
    assert undo.undo(st)
    _seed(st, es.BACKGROUND_SEED, (30, 30, 30))
    guard.closing(st)                             # e.g. a signal: snapshotted as 'closed'
    found = autosave.find_all(st.volume)
    assert [s.ended for s in found] == ["closed", "set aside"]
