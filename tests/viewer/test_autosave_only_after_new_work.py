"""The autosave writes a snapshot when there is new work since the last one, not every interval
while unsaved work just sits there: idle with one unsaved stroke, the shared CT session rewrote
the whole label and seed layers every interval (4 snapshots in 4 s at a 1 s interval; at 512³
that is ~384 MB written every two minutes for nothing)."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

from tagcast.viewer import autosave
from tagcast.viewer.editor import state as es

from tests.viewer.test_nothing_lost import FakeClock, _paint, _seed, _state
from tests.waiting import HANG_S


def _tick(keeper, st, clock, seconds):
    clock.now += seconds
    keeper.poll(st)
    keeper.join(HANG_S)


def test_idle_unsaved_work_is_written_once_and_new_work_again(tmp_path, monkeypatch):
    monkeypatch.setenv("TAGCAST_AUTOSAVE_DIR", str(tmp_path / "autosave"))
    st = _state()
    clock = FakeClock()
    keeper = autosave.Autosave(interval_s=120, clock=clock)
    keeper.poll(st)
    _paint(st)
    _tick(keeper, st, clock, 121)
    assert keeper.written == 1
    for _ in range(3):                      # idle: the snapshot on disk is the work as it is
        _tick(keeper, st, clock, 121)
    assert keeper.written == 1
    _seed(st, es.BACKGROUND_SEED)           # new work (a seed stroke) is written at the next one
    _tick(keeper, st, clock, 121)
    assert keeper.written == 2
    _tick(keeper, st, clock, 121)
    assert keeper.written == 2
    assert autosave.find(st.volume).n_seed_voxels > 0
