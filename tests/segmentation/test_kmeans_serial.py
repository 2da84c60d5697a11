"""The one-thread k-means assignment that kmeans_rounds uses for samples returns what the
parallel kernel returns, bit for bit (labels, per-centre sums and counts; the inertia to its
last bits, which the parallel kernel's own per-thread reduction does not fix)."""

import numpy as np
import pytest

from tagcast.segmentation import _kernels
from tagcast.segmentation.kmeans import _SERIAL_ROWS, kmeans_rounds


@pytest.mark.parametrize("n, d, k", [(1, 1, 2), (63, 1, 5), (60_000, 1, 5), (70_001, 3, 9)])
def test_serial_assignment_equals_the_parallel_kernel(n, d, k):
    rng = np.random.default_rng(n + d + k)
    X = rng.normal(0, 1, (n, d)).astype(np.float32)
    valid = rng.random(n) > 0.1
    cen = rng.normal(0, 1, (k, d))
    lab_p, lab_s = np.full(n, 255, np.uint8), np.full(n, 255, np.uint8)
    par = _kernels.kmeans_assign(X, valid, cen, lab_p)
    ser = _kernels.kmeans_assign_serial(X, valid, cen, lab_s)
    np.testing.assert_array_equal(lab_s, lab_p)
    assert np.array_equal(ser[0], par[0]) and np.array_equal(ser[1], par[1])  # exact
    assert ser[2] == pytest.approx(par[2], rel=1e-12)
    assert (lab_s[valid] < k).all() and (lab_s[~valid] == 255).all()


def test_kmeans_rounds_below_and_above_the_serial_size_agree_with_the_kernel():
    rng = np.random.default_rng(1)
    X = np.concatenate([rng.normal(m, 0.2, (_SERIAL_ROWS // 2, 1)) for m in (-1, 0, 1)])
    X = X.astype(np.float32)
    start = np.array([[-0.5], [0.1], [0.4]])
    for rows in (_SERIAL_ROWS // 4, X.shape[0]):  # the serial path, then the parallel one
        lab, cen, cnt, inertia = kmeans_rounds(X[:rows], start, rounds=3)
        ref_lab = np.full(rows, 255, np.uint8)
        sums, counts, _ = _kernels.kmeans_assign(X[:rows], np.ones(rows, np.bool_), cen, ref_lab)
        np.testing.assert_array_equal(lab, ref_lab)
        assert cnt.tolist() == counts.tolist() and len(inertia) == 4
