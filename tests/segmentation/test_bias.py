"""Bias-field (shading) correction: the fit, its evaluation on the grid, and what it does to a
segmentation of a shaded image whose classes overlap without it."""

import numpy as np
import pytest

from tagcast.segmentation import SegmentationError, SegmentParams, segment
from tagcast.segmentation.bias import bias_at, correct_bias, eval_bias_field, fit_bias_field, unit_coords


def _grid_coords(shape):
    idx = np.indices(shape).reshape(len(shape), -1)
    return [unit_coords(i, s) for i, s in zip(idx, shape)]


@pytest.mark.parametrize("shape", [(30, 24), (20, 16, 12)])
def test_fit_recovers_a_known_field_from_noisy_ratios(shape):
    coords = _grid_coords(shape)
    u = coords[0]
    truth = 1.0 + 0.15 * u - 0.1 * coords[-1] ** 2
    rng = np.random.default_rng(1)
    ratio = truth + rng.normal(0, 0.03, truth.size)
    ratio[::50] = 3.0  # misassigned voxels: the robust refit must ignore them
    coef = fit_bias_field(coords, ratio, degree=2)
    assert np.abs(bias_at(coef, coords, degree=2) - truth).max() < 0.01


def test_grid_evaluation_equals_the_pointwise_field_and_slabs_tile_it():
    shape = (9, 7, 5)
    coef = np.random.default_rng(2).normal(0, 0.1, 20)
    coef[0] = 1.0
    full = eval_bias_field(coef, shape, degree=3)
    assert np.allclose(full.ravel(), bias_at(coef, _grid_coords(shape), degree=3), atol=1e-6)
    assert np.array_equal(eval_bias_field(coef, shape, degree=3, slab=slice(3, 6)), full[3:6])


def test_correct_bias_divides_relative_to_the_reference_and_clamps():
    shape = (12, 10)
    coef = np.zeros(3)
    coef[0], coef[2] = 1.0, 0.5  # degree 1 in 2D: terms (0,0), (0,1), (1,0) → 1 + 0.5·u
    feats = np.full(shape + (2,), 0.5, np.float32)  # colour column, then an untouched extra one
    lo, hi = correct_bias(feats, coef, degree=1, reference=-1.0, n_colour=1, bounds=(0.8, 1.2),
                          chunk=5)
    field = np.clip(1.0 + 0.5 * unit_coords(np.arange(12), 12), 0.8, 1.2)
    assert (lo, hi) == pytest.approx((0.8, 1.2))
    assert np.allclose(feats[..., 0], -1.0 + 1.5 / field[:, None], atol=1e-6)
    assert np.all(feats[..., 1] == 0.5)


def test_fit_needs_enough_samples_and_a_positive_degree():
    with pytest.raises(SegmentationError, match="at least"):
        fit_bias_field([np.zeros(5), np.zeros(5)], np.ones(5), degree=2)
    with pytest.raises(SegmentationError, match="degree"):
        fit_bias_field([np.zeros(50)], np.ones(50), degree=0)


def _shaded_two_tissues(n=48):
    """Air, tissue A (100) and tissue B (140) under a ±30 % left-to-right shading: A on the
    bright side is as bright as B on the dark side, so no global threshold separates them."""
    x = unit_coords(np.arange(n), n)
    truth = np.zeros((n, n, n), np.uint8)
    truth[4:-4, 4:-4, 4:24] = 1
    truth[4:-4, 4:-4, 24:-4] = 2
    img = np.array([0.0, 100.0, 140.0], np.float32)[truth]
    img *= (1.0 + 0.3 * x)[:, None, None].astype(np.float32)
    img += np.random.default_rng(0).normal(0, 6, img.shape).astype(np.float32)
    return img, truth


def _worst_dice(truth, labels, res):
    cluster = np.zeros(int(labels.max()) + 1, np.int64)
    for o in res.objects:
        cluster[o.id] = o.cluster
    cl = cluster[labels]
    out = []
    for c in (1, 2):
        t = truth == c
        best = np.bincount(cl[t]).argmax()
        p = cl == best
        out.append(2 * np.count_nonzero(t & p) / (t.sum() + p.sum()))
    return min(out)


def test_correction_separates_tissues_that_shading_mixes():
    img, truth = _shaded_two_tissues()
    plain = segment(img, k=3, params=SegmentParams(bias_degree=0))
    fixed = segment(img, k=3, params=SegmentParams(bias_degree=1, bias_method="sharpen"))
    assert plain.report.bias_field_range is None
    lo, hi = fixed.report.bias_field_range
    assert lo < 0.85 and hi > 1.15  # the fitted field spans most of the true ±30 %
    assert _worst_dice(truth, fixed.labels, fixed) > 0.97
    assert _worst_dice(truth, plain.labels, plain) < 0.9
    assert isinstance(fixed.report.to_dict()["bias_field_range"], list)


def test_cluster_ratio_fit_is_trapped_where_the_shading_moved_a_tissue_across():
    """The documented reason the label-free fit is the default: fitted to voxel / centre
    ratios, B's dark side (assigned to A) leaks into the field and the fit stops short."""
    img, truth = _shaded_two_tissues()
    res = segment(img, k=3, params=SegmentParams(bias_degree=1, bias_method="clusters"))
    assert res.report.bias_field_range is not None
    assert _worst_dice(truth, res.labels, res) < 0.97


def test_an_unshaded_image_keeps_its_labels():
    img, truth = _shaded_two_tissues()
    flat = np.array([0.0, 100.0, 140.0], np.float32)[truth]
    flat += np.random.default_rng(0).normal(0, 6, flat.shape).astype(np.float32)
    res = segment(flat, k=3, params=SegmentParams(bias_degree=1))
    if res.report.bias_field_range is not None:  # applied: then it is flat
        lo, hi = res.report.bias_field_range
        assert 0.97 < lo <= hi < 1.03
    else:
        assert res.report.bias_note.startswith("rejected")
    ref = segment(flat, k=3, params=SegmentParams(bias_degree=0))
    assert np.mean(res.labels == ref.labels) > 0.999


def test_a_field_that_merges_real_regions_is_rejected():
    """A photograph's sky over its grass: the label-free fit would darken the top and brighten
    the bottom (a ±25 % field) and so merge them; the Davies–Bouldin check refuses it and the
    labels are those without correction."""
    from skimage import data

    img = data.camera().astype(np.float32)
    res = segment(img, k=4)
    assert res.report.bias_field_range is None
    assert res.report.bias_note.startswith("rejected: the fitted field")
    ref = segment(img, k=4, params=SegmentParams(bias_degree=0))
    assert np.array_equal(res.labels, ref.labels)


def test_ct_in_hounsfield_units_is_not_corrected():
    img, truth = _shaded_two_tissues()
    ct = img * 0 + np.array([-1000.0, 40.0, 300.0], np.float32)[truth]
    res = segment(ct, k=3)
    assert res.report.bias_field_range is None and "Hounsfield" in res.report.bias_note
