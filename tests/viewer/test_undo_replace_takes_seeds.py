"""Undoing a label replacement that brought a seed layer — an autosave **Restore**, a ``.seg.nrrd``
with its seed layer opened over the scene (File tab, a drop) — takes those seeds (and the cut
markers in them) away with the labels, and redo brings them back.

Found in the real window (docs/walk-session7.md): after a crash, **Restore**, then **Ctrl+Z**
("undo: restore autosaved edits") emptied the labels but left the 423 restored seeds and the
line "423 seed voxels, 54 voxels kept cut since Accept"; the next **Grow** grew four nameless
objects ("label 1" …) from them."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.errors import TagcastError
from tagcast.viewer import autosave
from tagcast.viewer.actions import files, undo
from tagcast.viewer.editor import cuts, grow_preview
from tagcast.viewer.editor import state as es

from tests.viewer.opening import open_file
from tests.viewer.test_nothing_lost import FakeClock, _paint, _seed, _state
from tests.waiting import HANG_S


def _seeds_and_a_cut(st):
    """Seeds for object 7 and the background, and a cut marker (erased from accepted 7)."""
    _paint(st, 7, (10, 10, 10))
    _seed(st, 7, (30, 30, 24))
    _seed(st, es.BACKGROUND_SEED, (6, 40, 24))
    ed = es.editor(st)
    ed.seeds[12, 12, 12] = es.BACKGROUND_SEED - 7     # 'cut from 7', as seed_follow leaves it
    es.seeds_touched(ed, None)
    return ed.seeds.copy()


def _no_seeds(st) -> bool:
    seeds = es.editor(st).seeds
    return seeds is None or not np.any(seeds)


def test_undoing_a_restore_takes_its_seeds_and_cuts_away_and_redo_brings_them_back():
    st = _state()
    keeper = autosave.Autosave(interval_s=0, clock=FakeClock())
    keeper.poll(st)
    saved = _seeds_and_a_cut(st)
    keeper.poll(st)
    keeper.join(HANG_S)
    assert keeper.written == 1

    fresh = _state()                                  # after a crash: the same volume again
    later = autosave.Autosave(clock=FakeClock())
    later.poll(fresh)
    autosave.restore(fresh, later.offer)
    assert np.array_equal(es.editor(fresh).seeds, saved)
    assert cuts.seed_count(es.editor(fresh).seeds) == int(((saved != 0) & (saved >= -1)).sum())

    assert undo.undo(fresh)
    assert fresh.status == "undo: restore autosaved edits"
    assert _no_seeds(fresh)                           # the seeds line counts none, no cut record
    with pytest.raises(TagcastError, match="nothing to grow"):
        grow_preview.start(fresh)                     # not four nameless objects

    assert undo.redo(fresh)
    assert np.array_equal(es.editor(fresh).seeds, saved)


def test_undoing_opening_a_seg_nrrd_with_seeds_takes_its_seed_layer_away(tmp_path):
    st = _state()
    saved = _seeds_and_a_cut(st)
    path = tmp_path / "work.seg.nrrd"
    files.save_labels_file(st, path)

    fresh = _state()
    _seed(fresh, 3, (14, 20, 20))                     # the scene's own seeds before the open
    own = es.editor(fresh).seeds.copy()
    open_file(fresh, path, "labels")
    assert np.array_equal(es.editor(fresh).seeds != 0, saved != 0)

    assert undo.undo(fresh)
    assert np.array_equal(es.editor(fresh).seeds, own)   # the seeds it had, not the file's
    assert undo.redo(fresh)
    assert np.array_equal(es.editor(fresh).seeds != 0, saved != 0)


def test_the_undo_history_counts_the_seed_layers_it_keeps():
    st = _state()
    keeper = autosave.Autosave(interval_s=0, clock=FakeClock())
    keeper.poll(st)
    _seeds_and_a_cut(st)
    keeper.poll(st)
    keeper.join(HANG_S)
    fresh = _state()
    later = autosave.Autosave(clock=FakeClock())
    later.poll(fresh)
    before = fresh.history.nbytes()
    autosave.restore(fresh, later.offer)
    labels_bytes = int(fresh.labels.ids.nbytes)
    assert fresh.history.nbytes() - before >= labels_bytes + int(es.editor(fresh).seeds.nbytes)
