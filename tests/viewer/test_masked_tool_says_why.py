"""A label tool whose whole change the Edit tab's masking (the brush's editable area / intensity
range, which Slicer applies to every effect) holds back says so, and which setting did it — the
CT walk (docs/walk-ct-tools.md): after Threshold's "Use as the brush's range" (200 … 3000 HU) a
Scissors cut of the liver said only "nothing changed"."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
from tagcast.viewer.editor import scissors
from tagcast.viewer.editor import state as es

from tests.viewer.test_editor import _file, state  # noqa: F401


def _an_object_and_an_outline_around_it(state):
    lab = _file(state)
    value = int(np.bincount(lab[lab > 0]).argmax())
    i, j, _ = np.nonzero(lab == value)
    outline = [(i.min() - 1, j.min() - 1), (i.max() + 1, j.min() - 1),
               (i.max() + 1, j.max() + 1), (i.min() - 1, j.max() + 1)]
    return value, outline


def test_a_cut_the_intensity_range_holds_back_names_the_range(state):
    value, outline = _an_object_and_an_outline_around_it(state)
    lo, hi = state.volume.value_range()
    es.set_brush(state, intensity_range=(float(hi) + 1.0, float(hi) + 2.0))   # nothing in range
    before = _file(state).copy()
    assert scissors.cut_in_slice(state, outline, axis=2) is None
    assert np.array_equal(_file(state), before)
    assert "nothing changed" in state.status
    assert "intensity range" in state.status and "kept" in state.status


def test_a_cut_the_editable_area_partly_holds_back_counts_what_it_kept(state):
    lab = _file(state).copy()
    values = [int(v) for v in np.unique(lab) if v]
    assert len(values) >= 2
    value = values[0]
    n, m = lab.shape[:2]
    whole_plane = [(-1, -1), (n, -1), (n, m), (-1, m)]
    es.set_brush(state, rule="over", over=value)        # only object `value` may change
    assert scissors.cut_in_slice(state, whole_plane, axis=2) is not None
    after = _file(state)
    assert not (after == value).any()
    others = int(((lab != 0) & (lab != value)).sum())
    assert np.array_equal(after[lab != value], lab[lab != value])
    assert f"{others} voxels kept" in state.status and f"object {value}" in state.status


def test_without_masking_the_line_stays_as_it_was(state):
    value, outline = _an_object_and_an_outline_around_it(state)
    assert scissors.cut_in_slice(state, outline, axis=2) is not None
    assert "editable area" not in state.status and "intensity range" not in state.status
