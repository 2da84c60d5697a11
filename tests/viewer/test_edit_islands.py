"""Islands operations the user can start — the three buttons and the click — run in the
background with progress and Cancel from 1 M voxels on (below that they are fast: see
islands.BACKGROUND_VOXELS); the result is applied by the frame's poll."""

import numpy as np
import pytest
from tagcast.model.labels import labels_from_array
from tagcast.model.lut import LookupTable
from tagcast.model.state import ViewerState
from tagcast.model.volume import Volume
from tagcast.viewer.actions import scene as scene_actions
from tagcast.viewer.actions import undo
from tagcast.viewer.editor import islands
from tagcast.viewer.editor import state as es

from tests.viewer.test_editor import (  # noqa: F401
    StandInGrower,
    _file,
    _seed,
    _snap,
    _two_piece_scene,
    state,
)
from tests.waiting import HANG_S


def _big_state(n=100):
    """A 100³ scene (the threshold): object 1 in two pieces, a big one and a 4³ one."""
    lab = np.zeros((n, n, n), np.uint8)
    lab[10:60, 10:60, 10:60] = 1
    lab[80:84, 80:84, 80:84] = 1
    st = ViewerState()
    vol = Volume(np.zeros(lab.shape, np.int16), (1.0, 1.0, 1.0), np.eye(4))
    lv = labels_from_array(lab, affine=np.eye(4), spacing=(1, 1, 1))
    scene_actions.load_scene(st, vol, lv, LookupTable.for_values(lv.values))
    return st


def test_every_islands_operation_runs_in_the_background_from_the_threshold_on():
    st = _big_state()
    assert st.labels.ids.size == islands.BACKGROUND_VOXELS
    big = int((_file(st) == 1).sum()) - 64
    for op in islands.ISLAND_OPS:
        job = islands.islands_op(st, op, 1)
        assert job.wait(HANG_S) and islands.poll_islands(st)
        undo.undo(st)
    es.editor(st).island_click = "remove"
    job = islands.island_click(st, (81, 81, 81))
    assert not isinstance(job, bool) and job.wait(HANG_S)
    assert (_file(st) == 1).sum() == big + 64                 # nothing yet: applied by the poll
    assert islands.poll_islands(st)
    assert (_file(st) == 1).sum() == big
    undo.undo(st)
    assert (_file(st) == 1).sum() == big + 64
    es.editor(st).island_click = "keep"
    job = islands.island_click(st, (81, 81, 81))
    assert job.wait(HANG_S) and islands.poll_islands(st)
    assert (_file(st) == 1).sum() == 64


def test_a_cancelled_click_changes_nothing():
    st = _big_state()
    before = _file(st).copy()
    job = islands.island_click(st, (81, 81, 81))
    job.cancel()
    job.wait(HANG_S)
    assert not islands.poll_islands(st) and (_file(st) == before).all()
    assert "cancelled" in st.status and not st.history.undo_stack


def test_the_click_in_the_background_matches_the_click_here(state):
    _two_piece_scene(state)
    for how in ("keep", "remove"):
        es.editor(state).island_click = how
        islands.island_click(state, (41, 41, 41), background=False)
        here = _snap(state)
        undo.undo(state)
        job = islands.island_click(state, (41, 41, 41), background=True)
        assert job.wait(HANG_S) and islands.poll_islands(state)
        assert (_file(state) == here[0]).all() and state.object_values() == here[1]
        undo.undo(state)


def test_a_click_waits_for_the_grow_preview(state):
    from tagcast.viewer.editor import grow_preview, islands

    _seed(state, 7, (30, 30, 24))
    job = grow_preview.start(state, factory=StandInGrower)
    assert job.wait(HANG_S) and grow_preview.poll(state)
    with pytest.raises(Exception, match="grow preview first"):
        islands.island_click(state, (30, 30, 24))


def test_islands_ui_bench_runs(capsys):
    from benchmarks.islands_ui_bench import main

    assert main(["--sizes", "12"]) == 0
    out = capsys.readouterr().out
    assert "12" in out and "UI thread" in out and out.count("/") >= 10
