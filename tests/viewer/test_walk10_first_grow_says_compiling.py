"""The first Grow after installing says that its kernels compile first.  CT walk (WALK7,
docs/walk-session10.md): in a fresh virtual environment on a ``git archive`` of HEAD, the
Edit tab's first Grow sat at "grow 25%" for about 2.5 minutes while numba compiled the grow's
kernels (``_numba_cache.uncached`` listed all three in a fresh archive), and neither the bar
nor the status line said why — ``tagcast grow`` says so on a terminal; the viewer said nothing.
The grows after it took seconds."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

from tagcast import _numba_cache
from tagcast.viewer.editor import grow_preview, objects
from tagcast.viewer.editor import state as es

from tests.viewer.test_editor import _seed
from tests.viewer.test_seeds_on_accepted_objects import state  # noqa: F401
from tests.waiting import HANG_S


def _start(state, monkeypatch, missing):
    """Two seeded objects and background; Grow with numba's cache lacking ``missing``."""
    monkeypatch.setattr(_numba_cache, "uncached", lambda kernels: list(missing))
    _seed(state, objects.create_object(state, "a"), (10, 10, 10))
    _seed(state, objects.create_object(state, "b"), (30, 30, 12))
    _seed(state, es.BACKGROUND_SEED, (2, 2, 2))
    job = grow_preview.start(state)
    line, label = state.status, grow_preview.bar_label(job)
    assert job.wait(HANG_S), "grow did not finish"
    assert grow_preview.poll(state), job.error
    return line, label


def test_a_grow_whose_kernels_are_not_cached_says_they_compile(state, monkeypatch):  # noqa: F811
    line, label = _start(state, monkeypatch, ["grow_kernels.push_seeds"])
    assert "compiling kernels" in line and "later grows" in line, line
    assert label.startswith("grow ") and label.endswith("first grow: compiling kernels"), label
    assert state.status.startswith("grow preview")   # the preview line as always afterwards


def test_a_grow_with_cached_kernels_says_nothing_of_compiling(state, monkeypatch):  # noqa: F811
    line, label = _start(state, monkeypatch, [])
    assert line == "growing from the seeds..."
    assert label.startswith("grow ") and label.endswith("%"), label
