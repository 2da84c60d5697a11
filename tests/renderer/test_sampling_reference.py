"""The CPU reference of the ID sampling rules: each convention of its docstring, checked."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import ndimage as ndi

from tagcast.renderer import sampling_reference as R
from tagcast.errors import TagcastError


def _random_ids(rng, shape=(5, 6, 7), n_ids=5):
    return rng.integers(0, n_ids, shape).astype(np.uint8)


def test_nearest_rounds_half_up_and_clamps():
    ids = np.arange(4, dtype=np.uint8).reshape(4, 1, 1)
    pts = np.array([[0.0, 0, 0], [0.49, 0, 0], [0.5, 0, 0], [2.5, 0, 0], [-3.0, 0, 0], [9.0, 0, 0]])
    assert R.sample_nearest(ids, pts).tolist() == [0, 0, 1, 3, 0, 3]


@pytest.mark.parametrize("rule", ["nearest", "membership"])
def test_voxel_centres_return_their_own_id(rule):
    rng = np.random.default_rng(1)
    ids = _random_ids(rng)
    grid = np.stack(np.meshgrid(*[np.arange(n) for n in ids.shape], indexing="ij"), -1).reshape(-1, 3)
    got = R.sample_ids(ids, grid.astype(float), rule)
    assert np.array_equal(got, ids.reshape(-1))


def test_membership_tie_goes_to_smaller_id_and_snap_agrees():
    ids = np.array([2, 5], np.uint8).reshape(2, 1, 1)
    mid = [[0.5, 0.0, 0.0]]
    assert R.sample_membership(ids, mid).tolist() == [2]
    assert R.sample_snap(ids, mid).tolist() == [2]
    ids_rev = np.array([5, 2], np.uint8).reshape(2, 1, 1)
    assert R.sample_membership(ids_rev, mid).tolist() == [2]
    assert R.sample_snap(ids_rev, mid).tolist() == [2]
    # just past the middle the larger-weighted side wins in both
    assert R.sample_membership(ids, [[0.5001, 0, 0]]).tolist() == [5]
    assert R.sample_snap(ids, [[0.5001, 0, 0]]).tolist() == [5]


def test_snap_never_yields_an_intermediate_id_but_membership_does():
    # a 2x2x2 cell: six corners hold ID 2, one holds 1, one holds 3
    ids = np.full((2, 2, 2), 2, np.uint8)
    ids[0, 0, 0] = 1
    ids[1, 1, 1] = 3
    centre = [[0.5, 0.5, 0.5]]
    assert R.sample_membership(ids, centre).tolist() == [2]
    assert R.sample_snap(ids, centre).tolist() in ([1], [3])
    # s = 6/8 * 0.5 + 1/8 * 1 = 0.5 exactly -> tie goes to the smaller (min) ID
    assert R.sample_snap(ids, centre).tolist() == [1]


def test_snap_counts_zero_weight_corners():
    # at the exact centre of the 5-voxel the cell is [0,1]^3: corners 5 (weight 1) and 3, 7 (weight 0)
    ids = np.zeros((2, 2, 2), np.uint8) + 7
    ids[0, 0, 0] = 5
    ids[0, 1, 0] = 3
    assert R.sample_snap(ids, [[0.0, 0.0, 0.0]]).tolist() == [3]      # s = (5-3)/(7-3) = 0.5 → min
    assert R.sample_membership(ids, [[0.0, 0.0, 0.0]]).tolist() == [5]


def test_simple_cells_return_the_shared_id():
    ids = np.full((3, 3, 3), 4, np.uint8)
    pts = np.random.default_rng(2).uniform(-1, 3, (200, 3))
    for rule in R.RULES:
        assert np.all(R.sample_ids(ids, pts, rule) == 4)


def test_unfocused_ids_count_as_anonymous_before_interpolation():
    ids = np.array([1, 2], np.uint8).reshape(2, 1, 1)
    focus = np.array([False, False, True])          # 1 hidden, 2 visible
    pts = [[0.0, 0, 0], [0.3, 0, 0], [0.7, 0, 0]]
    assert R.sample_nearest(ids, pts, focus).tolist() == [0, 0, 2]
    assert R.sample_membership(ids, pts, focus).tolist() == [0, 0, 2]
    assert R.sample_snap(ids, pts, focus).tolist() == [0, 0, 2]
    # IDs beyond the mask are unfocused
    assert R.apply_focus([0, 1, 2, 7], focus).tolist() == [0, 0, 2, 0]


def test_clamp_to_edge_equals_clamping_the_point():
    rng = np.random.default_rng(3)
    ids = _random_ids(rng)
    pts = rng.uniform(-3, 10, (2000, 3))
    clamped = np.clip(pts, 0, np.array(ids.shape) - 1)
    for rule in ("snap", "membership"):
        assert np.array_equal(R.sample_ids(ids, pts, rule), R.sample_ids(ids, clamped, rule))


def test_weights_match_scipy_linear_interpolation_with_edge_clamp():
    # independent check of weights and clamping: interpolating a colour channel per ID
    rng = np.random.default_rng(4)
    ids = _random_ids(rng, n_ids=6)
    table = rng.uniform(0, 1, (6, 4))
    pts = rng.uniform(-2, 9, (3000, 3))
    got = R.sample_rgba(ids, pts, table)
    for ch in range(4):
        want = ndi.map_coordinates(table[ids, ch], pts.T, order=1, mode="nearest")
        np.testing.assert_allclose(got[:, ch], want, atol=1e-12)


def _membership_one(corners, weights):
    totals = {}
    for c, w in zip(corners.tolist(), weights.tolist()):
        totals[c] = totals.get(c, 0.0) + w
    best = max(totals.values())
    return min(c for c, s in totals.items() if s == best)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n_ids=st.integers(2, 9))
def test_membership_matches_a_plain_loop_and_snap_matches_it_on_two_id_cells(seed, n_ids):
    rng = np.random.default_rng(seed)
    ids = _random_ids(rng, (3, 4, 3), n_ids)
    pts = rng.uniform(-0.5, 4.5, (300, 3))
    corners, weights = R.cell_corners(ids, pts)
    loop = np.array([_membership_one(c, w) for c, w in zip(corners, weights)])
    mem = R.sample_membership(ids, pts)
    assert np.array_equal(mem, loop)
    two = R.distinct_corner_count(ids, pts) == 2
    assert np.array_equal(R.sample_snap(ids, pts)[two], mem[two])


def test_rgba_blends_colours_and_match_finds_only_lut_colours():
    ids = np.array([1, 2], np.uint8).reshape(2, 1, 1)
    table = np.array([[0, 0, 0, 0], [1, 0, 0, 1], [0, 0, 1, 1]], float)
    col = R.sample_rgba(ids, [[0.0, 0, 0], [0.5, 0, 0], [1.0, 0, 0]], table)
    np.testing.assert_allclose(col[1], [0.5, 0, 0.5, 1])          # purple: nobody's colour
    assert R.match_lut_colour(col, table).tolist() == [1, -1, 2]
    assert R.is_lut_colour(col, table).tolist() == [True, False, True]
    # a hidden object's colour is no longer a candidate
    assert R.match_lut_colour(col, table, [False, True, False]).tolist() == [1, -1, -1]


def test_rgba_associated_keeps_hue_next_to_transparent_background():
    ids = np.array([0, 1], np.uint8).reshape(2, 1, 1)
    table = np.array([[0, 0, 0, 0], [1, 0.5, 0, 1]], float)
    straight = R.sample_rgba(ids, [[0.5, 0, 0]], table)[0]
    assoc = R.sample_rgba(ids, [[0.5, 0, 0]], table, associated=True)[0]
    np.testing.assert_allclose(straight, [0.5, 0.25, 0, 0.5])
    np.testing.assert_allclose(assoc, [1, 0.5, 0, 0.5])


def test_decision_margin_is_small_only_near_ties():
    ids = np.array([2, 5], np.uint8).reshape(2, 1, 1)
    m = R.decision_margin(ids, [[0.5, 0, 0], [0.75, 0, 0]], "membership")
    np.testing.assert_allclose(m, [0.0, 0.5])
    m = R.decision_margin(ids, [[0.5, 0, 0], [0.75, 0, 0]], "snap")
    np.testing.assert_allclose(m, [0.0, 0.25])
    m = R.decision_margin(ids, [[0.5, 0, 0], [0.9, 0, 0]], "nearest")
    assert m[0] == 0.0 and m[1] == pytest.approx(0.4)


@pytest.mark.parametrize("bad_ids, bad_pts, msg", [
    (np.zeros((2, 2), np.uint8), np.zeros((1, 3)), "3D integer"),
    (np.zeros((2, 2, 2), np.float32), np.zeros((1, 3)), "3D integer"),
    (np.zeros((2, 2, 2), np.uint8), np.zeros((1, 2)), r"\(N, 3\)"),
    (np.zeros((2, 2, 2), np.uint8), np.array([[np.nan, 0, 0]]), "NaN"),
])
def test_bad_input_raises_one_line_error(bad_ids, bad_pts, msg):
    with pytest.raises(TagcastError, match=msg):
        R.sample_membership(bad_ids, bad_pts)
    with pytest.raises(TagcastError, match="unknown sampling rule"):
        R.sample_ids(np.zeros((2, 2, 2), np.uint8), np.zeros((1, 3)), "cubic")
