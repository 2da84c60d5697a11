"""Phase 1.2: SOM initialisation (Fig. 8), training schedule and codebook → centres."""

import numpy as np
import pytest

from tagcast.segmentation import SegmentationError
from tagcast.segmentation.som import codebook_centres, init_codebook, propose_k, train_som


@pytest.mark.parametrize("rows,cols", [(4, 4), (2, 5)])
def test_initial_nodes_evenly_spaced_from_min_to_max(rows, cols):
    data = np.array([[0.2, -0.4, 0.9], [0.1, 0.0, 0.3]], np.float32)  # RGB rows
    cb = init_codebook(data, rows, cols)
    n = rows * cols
    interval = (0.9 - (-0.4)) / (n - 1)
    assert cb.shape == (n, 3)
    np.testing.assert_allclose(cb[0], -0.4, atol=1e-6)           # smallest of R, G, B
    np.testing.assert_allclose(cb[-1], 0.9, atol=1e-6)           # largest of R, G, B
    np.testing.assert_allclose(np.diff(cb[:, 0]), interval, atol=1e-6)
    assert np.all(cb == cb[:, :1])                                # same value in every band


def test_extra_feature_spread_over_its_own_range():
    data = np.array([[-1.0, 0.0], [1.0, 4.0]], np.float32)
    cb = init_codebook(data, 1, 5, n_colour=1)
    np.testing.assert_allclose(cb[:, 1], [0, 1, 2, 3, 4], atol=1e-6)


def test_training_finds_two_modes():
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.normal(-0.6, 0.02, 3000), rng.normal(0.6, 0.02, 1000)])[:, None]
    cb, hits, qe = train_som(x.astype(np.float32), rows=4, cols=4, steps=5000, refine_steps=2000)
    assert hits.sum() == 4000 and qe < 0.05
    cen = codebook_centres(cb, hits, 2, method="weighted_kmeans")
    np.testing.assert_allclose(cen[:, 0], [-0.6, 0.6], atol=0.05)


def test_training_is_deterministic_for_a_seed():
    x = np.random.default_rng(1).random((500, 2)).astype(np.float32)
    a = train_som(x, rows=3, cols=3, steps=300, refine_steps=100, seed=5)[0]
    b = train_som(x, rows=3, cols=3, steps=300, refine_steps=100, seed=5)[0]
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("method", ["weighted_kmeans", "ward", "even"])
def test_codebook_centres_sorted_and_k(method):
    cb = np.linspace(-1, 1, 16, dtype=np.float32).reshape(4, 4, 1)
    hits = np.arange(16).reshape(4, 4)  # node 0 has no hits: dropped
    cen = codebook_centres(cb, hits, 3, method=method)
    assert cen.shape == (3, 1)
    assert np.all(np.diff(cen[:, 0]) > 0)
    assert cen[0, 0] > -1.0 + 1e-6 or method != "even"


def test_background_first_spends_one_centre_on_the_dominant_dark_mode():
    vals = np.concatenate([np.linspace(-1, -0.8, 12), [0.0, 0.3, 0.6, 0.9]]).astype(np.float32)
    hits = np.array([1000] * 12 + [10, 10, 10, 10])
    cen = codebook_centres(vals.reshape(4, 4, 1), hits, 4, method="even", background_first=True)
    assert (cen[:, 0] < -0.5).sum() == 1 and (cen[:, 0] > -0.5).sum() == 3


def test_propose_k_three_groups():
    cb = np.array([-0.9, -0.85, -0.8, 0.0, 0.05, 0.1, 0.8, 0.85, 0.9], np.float32).reshape(3, 3, 1)
    assert propose_k(cb, np.ones((3, 3)), k_max=6) == 3


def test_bad_data_rejected():
    with pytest.raises(SegmentationError, match="NaN"):
        train_som(np.array([[np.nan], [1.0]]))
    with pytest.raises(SegmentationError, match="shape"):
        codebook_centres(np.zeros((2, 2, 1)), np.ones(3), 2)
