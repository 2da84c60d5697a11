"""The whole pipeline: 2D grey / colour / 3D, mask, progress, cancel, report, bad inputs, real CT."""

import json

import numpy as np
import pytest

from tagcast.segmentation import PHASES, Cancelled, SegmentationError, SegmentParams, segment


def blobs(ndim, n=32):
    img = np.zeros((n,) * ndim, np.float32)
    img[(slice(4, 12),) * ndim] = 100.0
    img[(slice(18, 28),) * ndim] = 200.0
    return img + np.random.default_rng(0).normal(0, 5, img.shape).astype(np.float32)


@pytest.mark.parametrize("ndim", [2, 3])
def test_two_blobs_become_two_objects(ndim):
    res = segment(blobs(ndim), k=3)
    assert res.labels.dtype == np.uint8 and res.labels.shape == (32,) * ndim
    assert sorted(np.unique(res.labels).tolist()) == [0, 1, 2]
    sizes = sorted(o.voxel_count for o in res.objects)
    # the default low-pass + 26-neighbour vote erode the edges and corners of a small cube (an
    # edge voxel of a cube has 11 inside and 15 outside neighbours); a square loses its corners
    assert sizes[0] == pytest.approx(8 ** ndim, rel=0.35 if ndim == 3 else 0.1)
    assert sizes[1] == pytest.approx(10 ** ndim, rel=0.35 if ndim == 3 else 0.1)
    # without the low-pass, Fisher and the vote the blobs come back voxel-exact
    exact = segment(blobs(ndim), k=3, params=SegmentParams(lowpass="none", fisher="off",
                                                           vote_iterations=0))
    assert sorted(o.voxel_count for o in exact.objects) == [8 ** ndim, 10 ** ndim]
    means = sorted(o.mean_intensity for o in res.objects)
    assert means == pytest.approx([100, 200], abs=5)
    assert res.report.n_objects == 2 and res.report.k_used == 3
    json.dumps(res.report.to_dict())
    json.dumps(res.to_dict())
    assert res.som_codebook.shape == (8, 8, 1)


def test_colour_2d_with_channel_axis():
    img = np.zeros((40, 40, 3), np.uint8)
    img[5:20, 5:20] = (200, 30, 30)     # red square
    img[22:38, 22:38] = (30, 30, 200)   # blue square, same brightness
    res = segment(img, k=3, channel_axis=-1)
    assert res.labels.shape == (40, 40)
    assert res.labels[10, 10] != res.labels[30, 30] and res.labels[10, 10] > 0
    assert res.som_codebook.shape[-1] == 3
    # the same image with the channel first gives the same labels
    res2 = segment(np.moveaxis(img, -1, 0), k=3, channel_axis=0)
    np.testing.assert_array_equal(res.labels, res2.labels)


def test_deterministic():
    a = segment(blobs(3, 24), k=4)
    b = segment(blobs(3, 24), k=4)
    np.testing.assert_array_equal(a.labels, b.labels)


def test_mask_restricts_work_and_outside_is_zero():
    img = blobs(3)
    mask = np.zeros(img.shape, bool)
    mask[16:, 16:, 16:] = True
    res = segment(img, k=2, mask=mask, spacing=(2.0, 2.0, 2.0))
    assert not res.labels[~mask].any()
    (obj,) = res.objects
    assert obj.bbox[0] == (18, 18, 18) or obj.bbox[0][0] >= 17
    assert obj.volume_ml == pytest.approx(obj.voxel_count * 8 / 1000)


def test_progress_reports_every_phase_and_cancel_stops():
    seen = []
    segment(blobs(2), k=3, progress=lambda name, f: seen.append((name, f)))
    names = [n for n, _ in seen]
    assert list(dict.fromkeys(names)) == list(PHASES)
    assert all(0.0 <= f <= 1.0 for _, f in seen)
    calls = []

    def cancel():
        calls.append(1)
        return len(calls) > 3

    with pytest.raises(Cancelled):
        segment(blobs(2), k=3, cancel=cancel)


def test_fisher_report_and_epsilon_split_counted():
    img = np.zeros((20, 60), np.float32)
    img[4:16, 4:16] = 100
    img[4:16, 44:56] = 100   # same intensity, far away: the split makes two objects
    img += np.random.default_rng(2).normal(0, 3, img.shape).astype(np.float32)
    res = segment(img, k=2, params=SegmentParams(fisher="sum", epsilon_mm=10))
    rep = res.report
    assert rep.split_created == 1 and len(res.objects) == 2
    assert {o.cluster for o in res.objects} == {1}
    assert rep.j_before is not None and rep.j_after >= rep.j_before
    assert set(rep.phase_seconds) == set(PHASES)


def test_many_objects_give_uint16():
    img = np.zeros((70, 70), np.float32)
    img[1::4, 1::4] = 100.0  # 18×18 = 324 separate single-pixel dots
    p = SegmentParams(vote_iterations=0, split_min_voxels=1, split_min_fraction=0.0, epsilon_mm=1.0,
                      lowpass="none")
    res = segment(img, k=2, params=p)
    assert res.labels.dtype == np.uint16 and len(res.objects) == 324


def test_median_default_removes_single_pixels_with_a_clear_error():
    img = np.zeros((70, 70), np.float32)
    img[1::4, 1::4] = 100.0  # single-pixel dots: the 3×3 median removes every one
    with pytest.raises(SegmentationError, match="constant after the low-pass"):
        segment(img, k=2)


def test_auto_k():
    img = np.zeros((30, 90), np.float32)
    img[:, 30:60] = 100
    img[:, 60:] = 200
    res = segment(img, k=None, params=SegmentParams(epsilon_mm=None))
    assert res.report.k_requested is None and 2 <= res.report.k_used <= 10


# ----------------------------------------------------------------------------- bad inputs

def test_nan_is_an_error():
    img = blobs(2)
    img[3, 3] = np.nan
    with pytest.raises(SegmentationError, match="1 NaN"):
        segment(img)


@pytest.mark.parametrize("ndim", [2, 3])
def test_constant_image_is_an_error(ndim):
    with pytest.raises(SegmentationError, match="constant"):
        segment(np.full((6,) * ndim, 7.0))


def test_one_voxel_volume_is_an_error():
    with pytest.raises(SegmentationError, match="single voxel"):
        segment(np.ones((1, 1, 1)))


def test_k_above_distinct_values_is_lowered_with_a_warning():
    img = np.zeros((20, 20), np.uint8)
    img[5:15, 5:15] = 50
    img[8:12, 8:12] = 90
    res = segment(img, k=6)
    assert res.report.k_used == 3
    assert any("distinct" in w for w in res.report.warnings)
    assert sorted(np.unique(res.labels).tolist()) == [0, 1, 2]


def test_wrong_channel_axis_names_the_shape():
    img = np.zeros((40, 50, 3), np.float32)
    with pytest.raises(SegmentationError, match=r"channel_axis=0 has 40 entries.*\(40, 50, 3\)"):
        segment(img, channel_axis=0)
    with pytest.raises(SegmentationError, match="out of range"):
        segment(img, channel_axis=3)


@pytest.mark.parametrize("kwargs,match", [
    ({"k": 1}, "k=1"), ({"k": 300}, "k=300"), ({"spacing": (1.0, 1.0, 1.0)}, "spacing"),
    ({"mask": np.ones((3, 3), bool)}, r"mask shape \(3, 3\)"), ({"params": {"k": 3}}, "SegmentParams"),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(SegmentationError, match=match):
        segment(blobs(2), **kwargs)


def test_4d_without_channel_axis():
    with pytest.raises(SegmentationError, match="not 2D or 3D"):
        segment(np.zeros((4, 4, 4, 4)))


# ----------------------------------------------------------------------------- real data

def test_shared_ct_air_lung_bone(totalseg_dir):
    import nibabel as nib
    ct = np.asarray(nib.load(totalseg_dir / "example_ct_sm.nii.gz").dataobj).astype(np.float32)
    seg = np.asarray(nib.load(totalseg_dir / "example_seg.nii.gz").dataobj)
    res = segment(ct, k=5, spacing=(3.0, 3.0, 3.0))
    assert res.labels.shape == ct.shape
    # air is the anonymous background
    assert np.mean(res.labels[ct < -900] == 0) > 0.95
    # the liver (TotalSegmentator 5) falls almost entirely into one soft-tissue cluster
    by_cluster = {o.id: o.cluster for o in res.objects}
    clus = np.vectorize(lambda i: by_cluster.get(int(i), 0))(res.labels[seg == 5])
    assert np.bincount(clus).max() / clus.size > 0.9
    # the brightest cluster is bone: most of its voxels carry a TotalSegmentator bone label
    bone_ids = list(range(25, 51)) + list(range(69, 79)) + list(range(91, 117))
    brightest = max(o.cluster for o in res.objects)
    in_brightest = np.isin(res.labels, [o.id for o in res.objects if o.cluster == brightest])
    assert np.mean(np.isin(seg[in_brightest], bone_ids)) > 0.5
