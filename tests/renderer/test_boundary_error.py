"""Measured facts of the boundary-error study (analytic phantom, CPU reference of each rule).

Numbers at 32³ (majority of 2³ per voxel), 200 000 random points, seed 0 — the study prints the
same kind of table at larger sizes (``python3 -m evaluation.interpolation_study``).
"""

from __future__ import annotations

import numpy as np
import pytest

from tagcast.renderer import sampling_reference as R
from evaluation import analytic_phantom as P
from evaluation import interpolation_study as S


@pytest.fixture(scope="module")
def measured():
    grid = P.make_grid(32, supersample=2)
    pts = P.random_points(200_000, grid.shape, seed=0)
    res = S.classify(grid, pts)
    res["ids"] = R.sample_all(grid, pts)
    res["grid"] = grid
    return res


def _err(res, rule, mask):
    return 1.0 - res["correct"][rule][mask].mean()


def test_the_phantom_has_cells_with_three_or_more_objects(measured):
    nd = measured["n_distinct"]
    assert (nd >= 3).sum() > 1000                        # enough for a stable rate
    assert set(np.unique(measured["grid"])) == set(range(8))   # every object survives the grid


def test_membership_beats_nearest_overall(measured):
    everything = np.ones(len(measured["truth"]), bool)
    assert _err(measured, "membership", everything) < _err(measured, "nearest", everything)
    two = measured["n_distinct"] == 2
    assert _err(measured, "membership", two) < _err(measured, "nearest", two)


def test_snap_equals_membership_on_two_object_cells_exactly(measured):
    two = measured["n_distinct"] == 2
    assert two.sum() > 10_000
    assert np.array_equal(measured["ids"]["snap"][two], measured["ids"]["membership"][two])


def test_snap_is_worse_than_membership_where_three_or_more_objects_meet(measured):
    # the paper's limitation: an intermediate ID can never win the universal threshold
    many = measured["n_distinct"] >= 3
    snap, mem = _err(measured, "snap", many), _err(measured, "membership", many)
    assert snap > mem + 0.1, (snap, mem)


def test_all_id_rules_agree_in_simple_cells(measured):
    one = measured["n_distinct"] == 1
    ids = measured["ids"]
    assert np.array_equal(ids["nearest"][one], ids["membership"][one])
    assert np.array_equal(ids["snap"][one], ids["membership"][one])


def test_rgba_gives_colours_of_no_object_in_boundary_cells(measured):
    two = measured["n_distinct"] == 2
    assert _err(measured, "rgba", two) > 0.9
    one = measured["n_distinct"] == 1
    assert _err(measured, "rgba", one) == pytest.approx(_err(measured, "nearest", one))


def test_error_shrinks_on_a_finer_grid():
    coarse = S.run_study(24, supersample=2, n_points=[100_000], seed=1)
    fine = S.run_study(48, supersample=2, n_points=[100_000], seed=1)
    pick = lambda res: next(r for r in res["rows"] if r["cell_class"] == "all")["error"]
    for rule in ("nearest", "membership"):
        assert pick(fine)[rule] < 0.7 * pick(coarse)[rule]
