"""Phase 1.3: few k-means rounds."""

import numpy as np
import pytest

from tagcast.segmentation import Cancelled, SegmentationError
from tagcast.segmentation.kmeans import kmeans_rounds


def test_rounds_move_centres_to_means():
    X = np.array([[0.0], [0.2], [0.9], [1.1]], np.float32)
    lab, cen, cnt, inertia = kmeans_rounds(X, np.array([[0.3], [0.5]]), rounds=3)
    assert lab.tolist() == [0, 0, 1, 1]
    np.testing.assert_allclose(cen[:, 0], [0.1, 1.0], atol=1e-6)
    assert inertia[-1] <= inertia[0]


def test_rounds_zero_only_assigns_and_valid_mask():
    X = np.array([[0.0], [1.0], [0.4]], np.float32)
    lab, cen, cnt, _ = kmeans_rounds(X, np.array([[0.0], [1.0]]), rounds=0,
                                     valid=np.array([True, True, False]))
    assert lab.tolist() == [0, 1, 255] and cnt.tolist() == [1, 1]


def test_cancel_between_rounds():
    X = np.zeros((10, 1), np.float32)
    with pytest.raises(Cancelled):
        kmeans_rounds(X, np.zeros((2, 1)), rounds=3, cancel=lambda: True)


def test_shape_mismatch_names_shapes():
    with pytest.raises(SegmentationError, match=r"\(4, 2\).*\(2, 1\)"):
        kmeans_rounds(np.zeros((4, 2)), np.zeros((2, 1)))
