"""The "adaptive" grow weighs each pair of objects' margins by how well their models tell the
pair's own held-out seeds apart (leave-one-fold-out on the seeds; docs/grow.md, "How well the
models separate")."""

import sys
from pathlib import Path

import numpy as np
from tagcast.segmentation import grow_models as gm

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from benchmarks import grow_cases as gc  # noqa: E402
from benchmarks import interactive_bench as ib  # noqa: E402


def _centres(n=64):
    return (np.arange(n, dtype=float) + 0.5)[None]


def test_folds_follow_the_strokes_along_the_axis_they_spread_on():
    # object 0: three 3-voxel strokes on slices z = 2, 10, 18; object 1: one stroke along y
    coords = np.array([[5, 5, 5, 5, 5, 5, 5, 5, 5, 9, 9, 9],
                       [1, 2, 3, 1, 2, 3, 1, 2, 3, 0, 4, 8],
                       [2, 2, 2, 10, 10, 10, 18, 18, 18, 7, 7, 7]])
    labels = np.array([0] * 9 + [1] * 3)
    folds = gm.seed_folds(coords, labels, 3)
    assert folds[:9].tolist() == [0, 0, 0, 1, 1, 1, 2, 2, 2]   # one stroke per fold
    assert folds[9:].tolist() == [0, 1, 2]


def test_models_that_separate_get_full_weight_and_alike_ones_none():
    rng = np.random.default_rng(0)
    n = 60
    bins = np.concatenate([rng.integers(10, 14, n),    # object 0
                           rng.integers(40, 44, n),    # object 1: far from 0
                           rng.integers(10, 14, n),    # object 2: drawn like 0
                           rng.integers(0, 64, n)])[None]   # 3: the background, no model
    labels = np.repeat([0, 1, 2, 3], n)
    folds = np.tile(np.arange(n) * 3 // n, 4)
    r = gm.pair_reliability(bins, labels, 4, _centres(), 1.0, folds, free=[3], weights=(1.0,))
    assert r[0, 1] == 1.0 and r[1, 2] == 1.0 and r[1, 0] == r[0, 1]
    assert r[0, 2] < 0.5 and r[2, 0] == r[0, 2]
    assert np.all(r[3] == 1.0) and np.all(r[:, 3] == 1.0)


def test_pair_weights_scale_the_margins_between_those_objects_only():
    bins = np.array([[10, 11, 10, 11, 40, 41, 25, 26]])
    labels = np.array([0, 0, 1, 1, 2, 2, 3, 3])
    base = gm.margin_tables(bins, labels, 4, _centres(), 1.0, free=[3], weights=(1.0,))
    ones = gm.margin_tables(bins, labels, 4, _centres(), 1.0, free=[3], weights=(1.0,),
                            pair_weight=np.ones((4, 4)))
    np.testing.assert_allclose(ones, base, atol=1e-6)     # every pair trusted: the old margin
    w = np.ones((4, 4))
    w[0, 2] = w[2, 0] = 0.0                                # 0 and 2 not trusted apart
    part = gm.margin_tables(bins, labels, 4, _centres(), 1.0, free=[3], weights=(1.0,),
                            pair_weight=w)
    assert part[0, 0, 40] == 0 and base[0, 0, 40] < -1      # 0 may take 2's values now ...
    assert part[1, 0, 40] == base[1, 0, 40] < -1            # ... 1 may not
    assert np.all(part[3] == 0)


def test_equal_looking_nuclei_start_better_and_keep_their_seeds(monkeypatch):
    case = gc.nuclei_case(n=32, count=8)
    with_pairs = ib.run_protocol(ib._tagcast("adaptive"), case, rounds=1, noc_cap=1,
                                 extend=False)
    monkeypatch.setattr(gm, "PAIR_FULL", 0.0)              # every pair trusted (before)
    before = ib.run_protocol(ib._tagcast("adaptive"), case, rounds=1, noc_cap=1, extend=False)
    # measured: round 0 0.814 with the pair weights, 0.770 without
    assert with_pairs["dice"][0] > before["dice"][0] + 0.03
    assert with_pairs["seed_changes"] == 0 and before["seed_changes"] == 0

