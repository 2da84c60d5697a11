"""Phase 1.4: eq. 4, the closed-form ΔJ against a brute-force recompute, the guard."""

import numpy as np
import pytest

from tagcast.segmentation.fisher import fisher_delta, fisher_ratio, fisher_refine


def brute_j(X, labels, reading):
    """eq. 4 computed from scratch, the slow obvious way."""
    ks = [c for c in np.unique(labels) if c != 255]
    means = [X[labels == c].mean(0) for c in ks]
    var = [X[labels == c].var(0) for c in ks]
    num = sum(((means[i] - means[j]) ** 2).sum() for i in range(len(ks)) for j in range(i + 1, len(ks)))
    den = sum((v ** 2).sum() if reading == "sum_sq" else v.sum() for v in var)
    return num / den


@pytest.mark.parametrize("reading", ["sum_sq", "sum"])
@pytest.mark.parametrize("d", [1, 3])
def test_j_and_delta_match_brute_force(reading, d):
    rng = np.random.default_rng(d)
    X = rng.normal(size=(200, d)).astype(np.float32) + np.repeat(np.arange(4), 50)[:, None]
    lab = rng.integers(0, 4, 200).astype(np.uint8)
    X64 = X.astype(np.float64)
    assert fisher_ratio(X, lab, k=4, reading=reading) == pytest.approx(brute_j(X64, lab, reading), rel=1e-6)
    for i, b in [(0, 1), (17, 3), (199, 0)]:
        if lab[i] == b:
            b = (b + 1) % 4
        moved = lab.copy()
        moved[i] = b
        expected = brute_j(X64, moved, reading) - brute_j(X64, lab, reading)
        j = brute_j(X64, lab, reading)
        # the sums-of-squares form and the two-pass variance differ at ~1e-9 relative
        assert fisher_delta(X, lab, i, b, k=4, reading=reading) == pytest.approx(expected, abs=1e-6 * j)
        assert abs(expected) > 1e-5 * j  # the move really changes J: the check is not vacuous


@pytest.mark.parametrize("reading", ["sum_sq", "sum"])
def test_sweep_raises_j_and_reports_the_true_j(reading):
    rng = np.random.default_rng(3)
    X = np.concatenate([rng.normal(0, 0.2, 300), rng.normal(1, 0.2, 300)]).astype(np.float32)[:, None]
    lab = (rng.random(600) < 0.5).astype(np.uint8)  # random start
    lab[:5], lab[300:305] = 0, 1
    new, info = fisher_refine(X, lab, k=2, reading=reading, sweeps=5, min_fraction=0.2)
    assert info["j_after"] > info["j_before"] and info["moves"] > 0
    # the incrementally maintained J equals a recompute from the final labels
    assert info["j_after"] == pytest.approx(brute_j(X.astype(np.float64), new, reading), rel=1e-6)


def test_guard_keeps_every_cluster_above_its_floor():
    rng = np.random.default_rng(4)
    X = rng.normal(size=(400, 2)).astype(np.float32)
    lab = rng.integers(0, 3, 400).astype(np.uint8)
    before = np.bincount(lab, minlength=3)
    new, _ = fisher_refine(X, lab, k=3, reading="sum_sq", sweeps=10, min_fraction=0.5)
    after = np.bincount(new, minlength=3)
    assert np.all(after >= np.floor(0.5 * before))


def test_masked_rows_never_move():
    X = np.array([[0.0], [0.1], [5.0], [1.0], [1.1]], np.float32)
    lab = np.array([0, 0, 255, 1, 0], np.uint8)
    new, _ = fisher_refine(X, lab, k=2, reading="sum", min_fraction=0.0)
    assert new[2] == 255


def test_nearest_only_keeps_bright_outliers_out_of_the_big_dark_cluster():
    # a huge dark cluster, a mid one, a bright one with a few very bright outliers: eq. 4
    # alone (Σv²) raises J by dumping the outliers into the far dark cluster
    rng = np.random.default_rng(7)
    parts = [rng.normal(-0.9, 0.05, 20000), rng.normal(0.0, 0.05, 3000),
             rng.normal(0.5, 0.05, 2000), np.full(30, 1.0)]
    X = np.concatenate(parts).astype(np.float32)[:, None]
    lab = np.repeat(np.array([0, 1, 2, 2], np.uint8), [len(p) for p in parts])
    free, _ = fisher_refine(X, lab, k=3, reading="sum_sq", min_fraction=0.9)
    assert np.any(free[-30:] == 0)  # the pathology, measured (6 of the 30 here)
    near, info = fisher_refine(X, lab, k=3, reading="sum_sq", min_fraction=0.9, nearest_only=True)
    assert not np.any(near[-30:] == 0)
    assert info["j_after"] >= info["j_before"]
