"""Phase 1.3 texture feature: the diagonal busyness factor (eq. 3)."""

import numpy as np
import pytest

from tagcast.segmentation.busyness import busyness_factor


def test_2d_uses_the_four_diagonals_only():
    img = np.zeros((5, 5))
    img[2, 2] = 1.0
    df = busyness_factor(img)
    assert df[2, 2] == 4.0                          # |1-0| for 4 diagonals
    assert df[1, 1] == 1.0 and df[3, 3] == 1.0      # a diagonal neighbour sees the spike once
    assert df[1, 2] == 0.0 and df[2, 1] == 0.0      # 4-neighbours are not diagonals


def test_3d_uses_the_eight_corners():
    img = np.zeros((5, 5, 5))
    img[2, 2, 2] = 2.0
    df = busyness_factor(img)
    assert df[2, 2, 2] == 16.0
    assert df[1, 1, 1] == 2.0 and df[1, 2, 2] == 0.0 and df[1, 1, 2] == 0.0


@pytest.mark.parametrize("ndim", [2, 3])
def test_flat_image_has_zero_busyness(ndim):
    assert not busyness_factor(np.full((4,) * ndim, 3.0)).any()
