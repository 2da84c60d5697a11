"""Modality detection (segmentation.modality), its defaults in segment(), and the overrides."""

import numpy as np
import pytest

from tagcast.segmentation import SegmentationError, SegmentParams, segment
from tagcast.segmentation.modality import DEFAULTS, detect_modality, hu_centres


def _ct(n=32, seed=0):
    """A CT-like volume in HU: air around a soft-tissue body (40) with two air-filled lungs
    (-850), a fat layer (-100) and a bone rod (400)."""
    rng = np.random.default_rng(seed)
    g = np.ogrid[:n, :n, :n]
    r2 = (g[0] - n / 2) ** 2 + (g[1] - n / 2) ** 2
    img = np.full((n, n, n), -1000.0, np.float32)
    img[np.broadcast_to(r2 < (0.45 * n) ** 2, img.shape)] = -100.0
    img[np.broadcast_to(r2 < (0.38 * n) ** 2, img.shape)] = 40.0
    for cx in (0.33 * n, 0.67 * n):
        lung = ((g[0] - cx) ** 2 + (g[1] - n / 2) ** 2 < (0.1 * n) ** 2) & (g[2] > 4) & (g[2] < n - 5)
        img[lung] = -850.0
    img[np.broadcast_to((g[0] - n / 2) ** 2 + (g[1] - 0.75 * n) ** 2 < 4, img.shape)] = 400.0
    return img + rng.normal(0, 10, img.shape).astype(np.float32)


def test_detects_ct_mr_photo_and_microscopy():
    ct = _ct()[..., None]
    assert detect_modality(ct, spacing=(1, 1, 1))[0] == "ct"
    mr = np.random.default_rng(1).uniform(0, 800, (16, 16, 16, 1)).astype(np.float32)
    assert detect_modality(mr, spacing=(1, 1, 3))[0] == "mr"
    assert detect_modality(mr, spacing=(0.0003, 0.0003, 0.001))[0] == "microscopy"
    photo = np.zeros((20, 30, 3), np.uint8)
    assert detect_modality(photo, spacing=(1, 1))[0] == "photo"
    assert detect_modality(np.zeros((20, 30, 1), np.uint8), spacing=(1, 1))[0] == "photo"
    assert detect_modality(np.zeros((20, 30, 1), np.uint16), spacing=(1, 1))[0] == "microscopy"


def test_segment_reports_the_modality_and_its_defaults():
    res = segment(_ct(), k=5, spacing=(2, 2, 2))
    assert res.report.modality == "ct" and "-500" in res.report.modality_reason
    for name, value in DEFAULTS["ct"].items():
        assert getattr(res.params, name) == value
    assert res.report.centre_rule == "hu"
    photo = (np.random.default_rng(0).uniform(0, 255, (40, 40, 3))).astype(np.uint8)
    res = segment(photo, k=3, channel_axis=-1)
    assert res.report.modality == "photo" and res.params.necks is DEFAULTS["photo"]["necks"]
    assert res.to_dict()["report"]["modality"] == "photo"


def test_a_value_set_by_the_caller_wins():
    res = segment(_ct(), k=5, spacing=(2, 2, 2),
                  params=SegmentParams(necks=False, centre_init="som"))
    assert res.report.modality == "ct" and res.params.necks is False
    assert res.report.centre_rule != "hu"
    res = segment(_ct(), k=5, params=SegmentParams(modality="generic"))
    assert res.report.modality == "generic" and res.report.modality_reason == "set in params"
    assert res.params.inner_background is False


def test_ct_lungs_are_told_apart_from_the_outside_air():
    img = _ct()
    n = 32
    g = np.ogrid[:n, :n, :n]
    in_lung = (((g[0] - 0.33 * n) ** 2 + (g[1] - n / 2) ** 2 < (0.08 * n) ** 2)
               & (g[2] > 6) & (g[2] < n - 7))
    # k = 4: air, fat, soft tissue, bone — the lungs fall into the air cluster, and the
    # inner-background rule gives them back as a cluster of their own
    res = segment(img, k=4, spacing=(2, 2, 2))
    assert res.report.inner_background_voxels > 0
    assert np.all(res.labels[0, 0, :] == 0)  # outside air: the anonymous background
    assert np.mean(res.labels[in_lung] > 0) > 0.95  # the lungs: objects
    generic = segment(img, k=4, spacing=(2, 2, 2), params=SegmentParams(modality="generic"))
    assert np.mean(generic.labels[in_lung] == 0) > 0.95  # without it they were background
    # k = 5 spends a centre on lung (-800 HU) itself
    res = segment(img, k=5, spacing=(2, 2, 2))
    assert np.mean(res.labels[in_lung] > 0) > 0.95 and np.all(res.labels[0, 0, :] == 0)


def test_hu_centres_and_bad_values():
    c = hu_centres(4, -1000.0, 1000.0)
    np.testing.assert_allclose(c[:, 0], [-1.0, -0.1, 0.04, 0.25])
    assert hu_centres(9, -1000, 1000) is None
    with pytest.raises(SegmentationError, match="modality"):
        SegmentParams(modality="xray")
    with pytest.raises(SegmentationError, match="spatial_prior"):
        SegmentParams(spatial_prior="crf")
    assert SegmentParams.from_json(SegmentParams(necks=True).to_json()).necks is True
