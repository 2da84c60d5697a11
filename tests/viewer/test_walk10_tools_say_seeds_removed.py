"""A tool that removes grow seeds under the voxels it changes says how many.  CT walk (WALK7,
docs/walk-session10.md): Threshold 200 … 3000 into a new object `bone` took 5 Background seed
voxels with it (the seed count fell from 971 to 966), and the line said only "3287 voxels
changed".  The seeds follow the voxels by design (a background seed under the new bone would
undo it at the next Grow); now the line says so."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
from tagcast.viewer.editor import cuts, threshold
from tagcast.viewer.editor import state as es

from tests.viewer.test_editor import _file, _seed, state  # noqa: F401


def _in_range(state, low, high):
    data = state.volume.data
    return (data >= low) & (data <= high) & (_file(state) == 0)


def test_threshold_over_background_seeds_says_how_many_it_removed(state):  # noqa: F811
    inside = np.argwhere(_in_range(state, 30, 50))    # the synthetic scene's soft tissue (40)
    where = inside[len(inside) // 2]
    _seed(state, es.BACKGROUND_SEED, tuple(int(c) for c in where))
    seeds = es.editor(state).seeds
    under = int(((seeds == es.BACKGROUND_SEED) & _in_range(state, 30, 50)).sum())
    before = cuts.seed_count(seeds)
    assert under > 0
    threshold.set_threshold(state, low=30, high=50)
    threshold.apply_threshold(state, 11)
    assert cuts.seed_count(es.editor(state).seeds) == before - under
    assert f"; {under} seed voxel{'s' * (under != 1)} under them removed" in state.status, state.status


def test_threshold_with_no_seeds_in_its_way_says_nothing_of_seeds(state):  # noqa: F811
    threshold.set_threshold(state, low=30, high=50)
    threshold.apply_threshold(state, 11)
    assert "changed" in state.status and "seed" not in state.status, state.status
