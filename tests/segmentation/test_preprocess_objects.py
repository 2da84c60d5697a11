"""Phase 1.1 filters, the [-1, 1] scaling, and the 2.1 object table."""

import numpy as np
import pytest

from tagcast.segmentation import SegmentationError
from tagcast.segmentation.objects import object_table
from tagcast.segmentation.preprocess import equalize, highpass, lowpass, unit_range


@pytest.mark.parametrize("ndim", [2, 3])
def test_filters_keep_shape_and_do_their_job(ndim):
    rng = np.random.default_rng(0)
    img = rng.normal(size=(12,) * ndim).astype(np.float32)
    smooth = lowpass(img, sigma=1.5)
    assert smooth.shape == img.shape and smooth.std() < 0.6 * img.std()
    med = lowpass(img, method="median", size=3)
    assert med.shape == img.shape and med.std() < img.std()
    sharp = highpass(img, amount=1.0, sigma=1.0)
    assert sharp.std() > img.std()
    eq = equalize(img)
    assert eq.min() >= 0 and eq.max() <= 1 and abs(np.median(eq) - 0.5) < 0.1


def test_adaptive_equalisation_2d_colour():
    img = np.random.default_rng(1).random((32, 32, 3)).astype(np.float32) * 0.2
    out = equalize(img, method="adaptive", channel_axis=-1)
    assert out.shape == img.shape and out.max() > 0.5


def test_unit_range_clips_and_scales():
    img = np.array([0.0, 50.0, 100.0, 1e6])
    out, lo, hi = unit_range(img, percentiles=(0, 100))
    assert out[0] == -1 and out[-1] == 1
    with pytest.raises(SegmentationError, match="constant"):
        unit_range(np.full(5, 2.0))


def test_object_table_counts_mm_and_boxes():
    lab = np.zeros((4, 5, 6), np.uint8)
    lab[1:3, 1:4, 2:6] = 3
    img = np.where(lab == 3, 10.0, 0.0)
    (obj,) = object_table(lab, img, spacing=(2.0, 2.0, 2.5))
    assert obj.id == 3 and obj.voxel_count == 24
    assert obj.volume_ml == pytest.approx(24 * 10.0 / 1000)
    assert obj.bbox == ((1, 1, 2), (3, 4, 6))
    assert obj.centroid == pytest.approx((1.5, 2.0, 3.5))
    assert obj.mean_intensity == 10.0
    assert obj.to_dict()["bbox"] == [[1, 1, 2], [3, 4, 6]]


def test_object_table_shape_mismatch():
    with pytest.raises(SegmentationError, match=r"\(2, 2\).*\(3, 3\)"):
        object_table(np.zeros((2, 2), np.uint8), np.zeros((3, 3)))
