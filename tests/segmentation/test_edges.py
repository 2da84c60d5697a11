"""Phase 1.5: Sobel edges of a square / cube, thinning, the length filter."""

import numpy as np
import pytest

from tagcast.segmentation import SegmentationError
from tagcast.segmentation.edges import sobel_edges, sobel_magnitude


@pytest.mark.parametrize("ndim", [2, 3])
def test_edges_of_a_square_lie_on_its_boundary(ndim):
    n = 24
    img = np.zeros((n,) * ndim, np.float32)
    img[(slice(6, 18),) * ndim] = 1.0
    e = sobel_edges(img, min_length=5)
    assert e.any()
    inner = np.zeros_like(e)
    inner[(slice(8, 16),) * ndim] = True
    outer = np.ones_like(e)
    outer[(slice(4, 20),) * ndim] = False
    assert not (e & inner).any() and not (e & outer).any()
    # thin: along the middle row the boundary is crossed by at most 2 edge pixels per side
    row = e[(12,) * (ndim - 1)]
    assert 2 <= row.sum() <= 4


def test_magnitude_of_a_step_matches_eq7():
    img = np.zeros((5, 5))
    img[:, 3:] = 1.0
    # 2D Sobel across a unit step: |Gx| = 1 + 2 + 1 = 4 at the two columns beside the step
    np.testing.assert_allclose(sobel_magnitude(img)[2], [0, 0, 4, 4, 0])


def test_short_edges_dropped_long_kept():
    img = np.zeros((40, 40), np.float32)
    img[5:35, 20:] = 1.0        # a long straight edge
    img[2:4, 2:4] = 1.0         # a tiny blob: short edge
    e = sobel_edges(img, min_length=12)
    assert e[10:30, 18:22].any()
    assert not e[0:7, 0:7].any()


def test_constant_image_has_no_edges():
    assert not sobel_edges(np.ones((8, 8))).any()


def test_bad_input():
    with pytest.raises(SegmentationError, match="shape"):
        sobel_edges(np.zeros(5))
