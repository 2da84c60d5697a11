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


def _ring_with_core(ndim, gap):
    """A square (2D) / cubic (3D) shell 2 voxels thick of cluster 1, 30 voxels across, and a
    core of cluster 1 at its centre, ``gap`` empty voxels from the shell on every side."""
    n = 30
    lab = np.zeros((n,) * ndim, np.uint8)
    lab[(slice(0, n),) * ndim] = 1
    lab[(slice(2, n - 2),) * ndim] = 0
    lab[(slice(2 + gap, n - 2 - gap),) * ndim] = 1
    return lab


@pytest.mark.parametrize("ndim", [2, 3])
def test_part_inside_anothers_box_but_far_from_its_voxels_stays_separate(ndim):
    lab = _ring_with_core(ndim, gap=8)  # nearest voxel centres 9 mm apart
    new, parent, created = epsilon_split(lab, epsilon_mm=5, min_voxels=4, min_fraction=0)
    assert created == 1 and parent.tolist() == [0, 1, 1]
    core = (slice(10, 20),) * ndim
    assert np.all(new[core] == 2) and np.count_nonzero(new == 2) == 10 ** ndim
    # the earlier bounding-box rule joined them (box gap 0)
    assert epsilon_split(lab, epsilon_mm=5, min_voxels=4, min_fraction=0,
                         distance="boxes")[2] == 0


@pytest.mark.parametrize("ndim", [2, 3])
def test_parts_within_epsilon_of_each_others_voxels_join(ndim):
    lab = _ring_with_core(ndim, gap=4)  # nearest voxel centres 5 mm apart
    assert epsilon_split(lab, epsilon_mm=5, min_voxels=4, min_fraction=0)[2] == 0
    assert epsilon_split(lab, epsilon_mm=4.9, min_voxels=4, min_fraction=0)[2] == 1
    # in 2 mm voxels the same layout is 10 mm apart
    sp = (2.0,) * ndim
    assert epsilon_split(lab, epsilon_mm=5, min_voxels=4, min_fraction=0, spacing=sp)[2] == 1
    assert epsilon_split(lab, epsilon_mm=10, min_voxels=4, min_fraction=0, spacing=sp)[2] == 0


def test_diagonal_distance_is_euclidean_and_linkage_is_transitive():
    lab = np.zeros((40, 40), np.uint8)
    lab[0:4, 0:4] = 1
    lab[7:11, 7:11] = 1      # corner to corner (3, 3) → (7, 7): 4·√2 = 5.66 mm
    lab[7:11, 15:19] = 1     # 5 mm right of the second, 12 from the first's corner
    assert epsilon_split(lab, epsilon_mm=5.5, min_voxels=4, min_fraction=0)[2] == 1
    new, _, created = epsilon_split(lab, epsilon_mm=5.7, min_voxels=4, min_fraction=0)
    assert created == 0 and np.all(new[lab > 0] == 1)  # a chain joins the far ends too


def test_groups_are_numbered_largest_first():
    lab = np.zeros((10, 60), np.uint8)
    lab[2:8, 2:6] = 1     # 24 voxels
    lab[2:8, 20:30] = 1   # 60: keeps ID 1
    lab[2:8, 44:50] = 1   # 36 → ID 2; the first part → ID 3
    new, parent, created = epsilon_split(lab, epsilon_mm=5, min_voxels=4)
    assert created == 2 and parent.tolist() == [0, 1, 1, 1]
    assert new[4, 25] == 1 and new[4, 46] == 2 and new[4, 3] == 3


def test_unknown_distance_rule_is_refused():
    from tagcast.segmentation import SegmentationError
    with pytest.raises(SegmentationError, match="distance must be one of"):
        epsilon_split(np.ones((4, 4), np.uint8), epsilon_mm=5, distance="centroids")


def _two_cubes(side, gap_voxels):
    """Two cubes of ``side`` voxels of cluster 1 along the last axis, ``gap_voxels`` background
    voxels between them (nearest voxel centres gap + 1 voxels apart)."""
    n = 2 * side + gap_voxels + 4
    lab = np.zeros((side + 4, side + 4, n), np.uint8)
    lab[2:2 + side, 2:2 + side, 2:2 + side] = 1
    lab[2:2 + side, 2:2 + side, 2 + side + gap_voxels:2 + 2 * side + gap_voxels] = 1
    return lab


def test_relative_rule_keeps_small_parts_two_voxels_apart_separate():
    # two 6³ parts (equivalent radius 3.7 mm at 1 mm) whose nearest voxels are 2 mm apart:
    # epsilon 5 mm alone joins them; within half the smaller radius (1.86 mm) they stay apart
    lab = _two_cubes(6, 1)
    assert epsilon_split(lab, epsilon_mm=5, min_voxels=4)[2] == 0
    assert epsilon_split(lab, epsilon_mm=5, min_voxels=4, radius_fraction=0.5)[2] == 1
    # a fraction whose reach covers 2 mm (0.6 × 3.72 = 2.23) joins them again
    assert epsilon_split(lab, epsilon_mm=5, min_voxels=4, radius_fraction=0.6)[2] == 0


def test_relative_rule_still_joins_large_parts_within_epsilon():
    # 20³ parts (radius 12.4 mm): half of it (6.2 mm) exceeds epsilon, which decides alone
    lab = _two_cubes(20, 1)
    assert epsilon_split(lab, epsilon_mm=5, min_voxels=4, radius_fraction=0.5)[2] == 0
    far = _two_cubes(20, 5)  # nearest voxels 6 mm apart: beyond epsilon
    assert epsilon_split(far, epsilon_mm=5, min_voxels=4, radius_fraction=0.5)[2] == 1


def test_relative_rule_is_the_same_at_any_spacing():
    # scaled together, the parts' radii and their distance keep their ratio
    lab = _two_cubes(6, 1)
    for mm in (0.25, 0.5, 1.0):
        got = epsilon_split(lab, epsilon_mm=5, min_voxels=4, spacing=(mm,) * 3,
                            radius_fraction=0.5)[2]
        assert got == 1, mm


def test_group_parts_by_voxel_distance_honours_each_parts_reach():
    from tagcast.segmentation.split import group_parts_by_voxel_distance

    pts = {1: np.array([[0.0, 0.0]]), 2: np.array([[0.0, 3.0]])}
    bx = {1: (slice(0, 1), slice(0, 1)), 2: (slice(0, 1), slice(3, 4))}
    assert len(group_parts_by_voxel_distance(pts, bx, (1, 1), 4.0)) == 1
    assert len(group_parts_by_voxel_distance(pts, bx, (1, 1), 4.0, {1: 9.0, 2: 2.9})) == 2
    assert len(group_parts_by_voxel_distance(pts, bx, (1, 1), 4.0, {1: 9.0, 2: 3.0})) == 1


def test_bad_radius_fraction_is_refused():
    from tagcast.segmentation import SegmentationError
    with pytest.raises(SegmentationError, match="radius_fraction"):
        epsilon_split(np.ones((4, 4), np.uint8), epsilon_mm=5, radius_fraction=0)


def test_pipeline_default_keeps_two_small_parts_three_voxels_apart_separate():
    # two 8³ cubes (equivalent radius 5.0 mm at 1 mm) with 2 background voxels between them
    # (nearest voxels 3 mm apart): the default relative bound (0.2 × 5.0 = 1.0 mm) keeps them two
    # objects; the rule before (epsilon 5 mm alone, split_radius_fraction=None) joins them
    from tagcast.segmentation import SegmentParams, segment

    img = np.zeros((16, 16, 26), np.float32)
    img[4:12, 4:12, 4:12] = 200.0
    img[4:12, 4:12, 14:22] = 200.0
    assert SegmentParams().split_radius_fraction == 0.2
    new = segment(img, k=2, params=SegmentParams(modality="generic"))
    old = segment(img, k=2, params=SegmentParams(modality="generic", split_radius_fraction=None))
    a, b = (8, 8, 8), (8, 8, 18)  # the cubes' centres
    assert new.labels[a] > 0 and new.labels[b] > 0 and new.labels[a] != new.labels[b]
    assert new.report.split_created == 1
    assert old.labels[a] == old.labels[b] > 0 and old.report.split_created == 0


def test_default_fraction_two_voxels_apart_at_1mm_small_stay_apart_large_join():
    # nearest voxels 2 mm apart at 1 mm: 6³ parts (radius 3.7 mm, 0.2 × = 0.74 mm) stay two
    # objects; 20³ parts (radius 12.4 mm, 0.2 × = 2.48 mm) join, as epsilon alone joins both
    from tagcast.segmentation import SegmentParams

    f = SegmentParams().split_radius_fraction
    small, large = _two_cubes(6, 1), _two_cubes(20, 1)
    assert epsilon_split(small, epsilon_mm=5, min_voxels=4, radius_fraction=f)[2] == 1
    assert epsilon_split(large, epsilon_mm=5, min_voxels=4, radius_fraction=f)[2] == 0
    assert epsilon_split(small, epsilon_mm=5, min_voxels=4, radius_fraction=None)[2] == 0
