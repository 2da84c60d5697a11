"""Threshold into an object says how many in-range voxels other objects kept (WALK5, session 8):
in an edit region whose every voxel belonged to an object, 'threshold 20 … 3000 into bright'
said only "nothing changed" — *over other objects* was off, and nothing said so."""

from __future__ import annotations

import numpy as np

from tagcast.viewer.editor import threshold

from tests.viewer.test_editor import _file, state  # noqa: F401


def test_nothing_changed_names_the_in_range_voxels_of_other_objects(state):  # noqa: F811
    data, lab = state.volume.data, _file(state)
    lo, hi = (float(x) for x in np.percentile(data[lab != 0], [40, 60]))
    in_range = (data >= lo) & (data <= hi)
    held = int((in_range & (lab != 0)).sum())
    free = int((in_range & (lab == 0)).sum())
    assert held > 0
    threshold.set_threshold(state, low=lo, high=hi)
    threshold.apply_threshold(state, 11)
    assert f"{free} voxel" in state.status or free == 0
    assert f"{held} in-range voxels of other objects kept" in state.status, state.status
    assert "over other objects" in state.status


def test_over_other_objects_says_nothing_of_them(state):  # noqa: F811
    threshold.set_threshold(state, low=100, high=130, overwrite=True)
    threshold.apply_threshold(state, 11)
    assert "other objects kept" not in state.status
