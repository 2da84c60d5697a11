"""A small bright mode (a lesion) keeps a cluster of its own; the 3³ median kernel is exact."""

import numpy as np
import pytest
from scipy import ndimage as ndi

from tagcast.segmentation import SegmentParams, segment
from tagcast.segmentation.kmeans import kmeans_rounds
from tagcast.segmentation.preprocess import lowpass


def _body_with_lesion(rng):
    vol = rng.normal(0.0, 8.0, (48, 48, 48)).astype(np.float32)  # air
    z, y, x = np.mgrid[:48, :48, :48]
    body = (x - 24) ** 2 + (y - 24) ** 2 + (z - 24) ** 2 < 20 ** 2
    organ = (x - 20) ** 2 + (y - 24) ** 2 + (z - 24) ** 2 < 9 ** 2
    lesion = (x - 18) ** 2 + (y - 22) ** 2 + (z - 24) ** 2 < 3 ** 2  # 93 voxels, 0.1 % of the volume
    vol[body] += 100
    vol[organ] += 60
    vol[lesion] += 140  # 300: the brightest, few voxels
    return vol, lesion


@pytest.mark.parametrize("bright_tail", [True, False])
def test_lesion_gets_its_own_object(bright_tail):
    vol, lesion = _body_with_lesion(np.random.default_rng(1))
    # without the tail centre, "even" centres (k − 1 nodes along the brightness order) have no
    # node up there and the lesion merges with the organ; (Ward, which centres="select" may
    # keep, can give it a cluster of a third of its voxels even so)
    params = SegmentParams(bright_tail=bright_tail, centres="select" if bright_tail else "even")
    res = segment(vol, k=4, params=params)
    bright = [o for o in res.objects if o.mean_intensity > 250]
    if not bright_tail:
        assert res.report.bright_tail_voxels == 0 and not bright
        return
    assert res.report.bright_tail_voxels > 0 and len(bright) == 1
    mine = res.labels == bright[0].id
    # its voxels lie in the lesion; the 3×3×3 median and the vote erode its surface layer
    assert np.count_nonzero(mine & lesion) >= 0.9 * np.count_nonzero(mine)
    assert np.count_nonzero(mine & lesion) >= 0.3 * lesion.sum()


def test_fixed_centre_does_not_move():
    X = np.array([[0.0], [0.1], [0.5], [0.9], [1.0]], np.float32)
    _, cen, _, _ = kmeans_rounds(X, np.array([[0.0], [0.8]]), rounds=3,
                                 fixed=np.array([False, True]))
    assert cen[1, 0] == 0.8 and cen[0, 0] != 0.0


@pytest.mark.parametrize("shape", [(30, 31, 32), (130, 20, 9), (40, 45), (1, 7, 3)])
def test_median_kernel_matches_scipy(shape):
    a = np.random.default_rng(0).normal(size=shape).astype(np.float32)
    np.testing.assert_array_equal(lowpass(a, method="median", size=3),
                                  ndi.median_filter(a, size=3, mode="nearest"))
