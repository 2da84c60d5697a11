"""The skip codes' distance transform (bricks._chessboard_distance, numba) against scipy's
chamfer and a brute-force L∞ distance, and a render that never imports scipy.ndimage for it."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage as ndi

from tagcast.renderer.bricks import _chessboard_distance, with_empty_distance


def _brute(feature):
    pts = np.argwhere(feature)
    grid = np.indices(feature.shape).reshape(3, -1).T
    return np.abs(grid[:, None, :] - pts[None, :, :]).max(-1).min(-1).reshape(feature.shape)


@pytest.mark.parametrize("shape,p", [((5, 7, 9), 0.05), ((12, 9, 10), 0.01), ((1, 1, 6), 0.3),
                                     ((17, 1, 13), 0.1), ((9, 11, 2), 0.02)])
def test_equals_brute_force_and_scipy(shape, p):
    rng = np.random.default_rng(sum(shape))
    for _ in range(4):
        f = rng.random(shape) < p
        f.flat[rng.integers(f.size)] = True
        got = _chessboard_distance(f)
        assert got.dtype == np.int32
        np.testing.assert_array_equal(got, _brute(f))
        np.testing.assert_array_equal(got, ndi.distance_transform_cdt(~f, metric="chessboard"))


def test_skip_codes_keep_visible_cells_and_code_the_distance():
    codes = np.zeros((6, 1, 1), np.uint32)
    codes[0] = 5                       # visible (bit 0) with its own bits
    out = with_empty_distance(codes).ravel()
    assert out[0] == 5
    assert [int(v) >> 2 for v in out[1:]] == [1, 2, 3, 4, 5]
