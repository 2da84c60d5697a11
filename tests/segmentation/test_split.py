"""Phase 1.6b: the epsilon split."""

import numpy as np
import pytest

from tagcast.segmentation.split import epsilon_split


@pytest.mark.parametrize("ndim", [2, 3])
def test_two_distant_blobs_become_two_objects(ndim):
    lab = np.zeros((12,) * (ndim - 1) + (40,), np.uint8)
    lab[(slice(2, 8),) * (ndim - 1) + (slice(2, 8),)] = 1
    lab[(slice(2, 8),) * (ndim - 1) + (slice(30, 36),)] = 1
    new, parent, created = epsilon_split(lab, epsilon_mm=10, min_voxels=4)
    assert created == 1
    ids = sorted(np.unique(new).tolist())
    assert ids == [0, 1, 2] and parent.tolist() == [0, 1, 1]
    assert np.all(new[lab == 0] == 0)
    assert np.count_nonzero(new == 1) == np.count_nonzero(new == 2)


def test_close_blobs_stay_one_object_and_spacing_counts():
    lab = np.zeros((10, 30), np.uint8)
    lab[2:6, 2:6] = 1
    lab[2:6, 10:14] = 1  # gap of 4 voxels
    assert epsilon_split(lab, epsilon_mm=5, min_voxels=4)[2] == 0
    # the same gap in 2 mm voxels is 8 mm: now it splits
    assert epsilon_split(lab, epsilon_mm=5, min_voxels=4, spacing=(2.0, 2.0))[2] == 1


def test_small_fragments_stay_with_their_cluster():
    lab = np.zeros((10, 40), np.uint8)
    lab[2:8, 2:8] = 1
    lab[5, 35] = 1  # one far voxel: not dense enough
    new, _, created = epsilon_split(lab, epsilon_mm=5, min_voxels=4)
    assert created == 0 and new[5, 35] == 1


def test_background_not_split():
    lab = np.ones((10, 40), np.uint8)
    lab[:, 18:22] = 0
    lab[:, :2] = 0
    new, _, created = epsilon_split(lab, epsilon_mm=1, min_voxels=4)
    assert created == 1  # cluster 1 splits in two; the 0 pieces stay 0
    assert np.all(new[lab == 0] == 0)
