"""Why correction rounds lower the mean Dice (benchmarks/grow_drops.py): the split of a round
into new seeds / model refit / front order, on grow_cases' touching-boxes volume, where round 2
drops and the refit is what lowers it (docs/grow.md, "Why rounds drop")."""

import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from tagcast.segmentation import SeedGrower  # noqa: E402

from benchmarks import grow_cases as gc  # noqa: E402
from benchmarks import grow_drops as gd  # noqa: E402


def test_frozen_tables_of_the_same_seeds_give_the_fresh_grow():
    img, truth, spacing, occupied = gc.touching_case(n=24)
    seeds = gc.draw_seeds(truth, occupied=occupied)
    grower = SeedGrower(img, spacing=spacing, method="adaptive")   # its tables
    fresh = gd._grow(grower, seeds)
    tables = grower._last["tables"].copy()
    np.testing.assert_array_equal(gd._grow(grower, seeds, tables), fresh)


def test_round_two_of_the_touching_case_drops_through_the_refit_far_from_its_disc(monkeypatch):
    from tagcast.segmentation import grow_models as gm

    monkeypatch.setattr(gm, "EDGE_SCALE", 0.0)   # every seed counts 1: the old models
    rows = gd.diagnose(gc.touching_case(n=48), rounds=2, noc_cap=2)
    assert [r["round"] for r in rows] == [1, 2]
    assert rows[0]["E_prev"] == rows[0]["before"]       # round 0 is a fresh grow
    assert all(r["seed_changes"] == 0 for r in rows)    # no seed voxel changed label
    r2 = rows[1]
    # measured: 0.8744 -> 0.8661; frozen models 0.8834 (the disc alone helps), refit 0.8661
    assert r2["refit"] and r2["after"] == r2["E_new"]   # a refit round is a fresh grow
    assert r2.get("drop") and r2["E_frozen"] > r2["E_prev"] > r2["E_new"] + 0.005
    lost, bins = r2["lost_refit"]                       # right→wrong voxels of the refit
    assert lost > 1000 and bins[2] > lost / 2           # most > 20 mm from the new disc


def test_with_edge_seeds_down_weighted_no_round_of_the_touching_case_drops():
    rows = gd.diagnose(gc.touching_case(n=48), rounds=5, noc_cap=5)
    # measured: 0.8187 → 0.8517 → 0.8638 → 0.9079 → 0.9168 → 0.9303 (every seed counting 1:
    # 0.8236 → 0.8744 → 0.8661 → 0.9045 → 0.9206 → 0.9298, round 2 drops)
    dice = [rows[0]["before"]] + [r["after"] for r in rows]
    assert all(b >= a for a, b in zip(dice, dice[1:])), dice
    assert dice[-1] > 0.925 and all(r["seed_changes"] == 0 for r in rows)


def test_seed_weights_fall_with_the_relief(monkeypatch):
    from tagcast.segmentation import grow_models as gm

    w = gm.seed_weights([0.0, gm.EDGE_SCALE, 3 * gm.EDGE_SCALE])
    np.testing.assert_allclose(w, [1.0, 0.5, 0.1])
    monkeypatch.setattr(gm, "EDGE_SCALE", 0.0)
    assert np.all(gm.seed_weights([0.0, 50.0]) == 1.0)


def test_the_experiment_knobs_of_the_models_change_the_margins(monkeypatch):
    from tagcast.segmentation import grow_models as gm

    centres = np.arange(64, dtype=float)[None] + 0.5
    bins = np.array([[10, 11, 10, 11, 40, 41]])
    labels = np.array([0, 0, 1, 1, 2, 2])
    base = gm.margin_tables(bins, labels, 3, centres, 1.0, weights=(1.0,))
    monkeypatch.setattr(gm, "PRIOR_COUNT", 10.0)   # shrunk to the pooled histogram
    shrunk = gm.margin_tables(bins, labels, 3, centres, 1.0, weights=(1.0,))
    assert 0 < -shrunk[0, 0, 40] < -base[0, 0, 40]   # object 0 at object 2's bin: cheaper
    monkeypatch.setattr(gm, "PRIOR_COUNT", 0.0)
    monkeypatch.setattr(gm, "REFERENCE", "pooled")  # against the pooled model, not the best
    pooled = gm.margin_tables(bins, labels, 3, centres, 1.0, weights=(1.0,))
    assert np.all(pooled[0, 0, 8:14] == 0) and pooled[0, 0, 40] < -1
