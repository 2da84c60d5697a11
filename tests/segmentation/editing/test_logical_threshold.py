"""Logical operators against set algebra; Threshold against numpy comparisons."""

import numpy as np
import pytest
from tagcast.segmentation.editing import EditingError, logical, threshold


def _labels(ndim, seed=0):
    rng = np.random.default_rng(seed)
    shape = (12, 14) if ndim == 2 else (8, 9, 10)
    return rng.choice(np.array([0, 0, 0, 1, 2, 3], np.uint8), size=shape)


@pytest.mark.parametrize("ndim", [2, 3])
@pytest.mark.parametrize("op", ["copy", "add", "subtract", "intersect", "invert"])
def test_against_set_algebra_with_a_mask(ndim, op):
    lab = _labels(ndim)
    b = np.random.default_rng(1).random(lab.shape) < 0.4
    a = lab == 1
    want = {"copy": b, "add": a | b, "subtract": a & ~b, "intersect": a & b, "invert": ~a}[op]
    for overwrite in (False, True):
        out = logical(op, lab, 1, None if op == "invert" else b, overwrite=overwrite)
        free = (lab == 0) | (lab == 1) if not overwrite else np.ones(lab.shape, bool)
        assert np.array_equal(out == 1, (want & free) | (a & want))
        assert np.array_equal(out == 0, (lab == 0) & ~(want & free) | (a & ~want))
        for other in (2, 3):             # what a does not take keeps its label
            assert np.array_equal(out == other, (lab == other) & ~(want & free))


def test_with_a_label_value_b_moves_to_a():
    lab = np.array([[1, 1, 2, 2, 0, 3]], np.uint8)
    assert logical("add", lab, 1, 2).tolist() == [[1, 1, 1, 1, 0, 3]]
    assert logical("copy", lab, 1, 2).tolist() == [[0, 0, 1, 1, 0, 3]]
    assert logical("subtract", lab, 1, 2).tolist() == lab.tolist()     # disjoint in one map
    assert logical("intersect", lab, 1, 2).tolist() == [[0, 0, 2, 2, 0, 3]]
    assert logical("invert", lab, 1).tolist() == [[0, 0, 2, 2, 1, 3]]
    assert logical("invert", lab, 1, overwrite=True).tolist() == [[0, 0, 1, 1, 1, 1]]


def test_a_new_value_is_made_and_the_dtype_widened():
    lab = np.array([[0, 5, 5]], np.uint8)
    out = logical("copy", lab, 300, 5)
    assert out.dtype == np.uint16 and out.tolist() == [[0, 300, 300]]
    assert lab.tolist() == [[0, 5, 5]]


def test_logical_bad_arguments():
    lab = _labels(3)
    with pytest.raises(EditingError, match="op 'xor'"):
        logical("xor", lab, 1, 2)
    with pytest.raises(EditingError, match="needs a modifier"):
        logical("add", lab, 1)
    with pytest.raises(EditingError, match="two different"):
        logical("add", lab, 1, 1)
    with pytest.raises(EditingError, match=r"b shape \(3, 3\) differs"):
        logical("add", lab, 1, np.zeros((3, 3), bool))
    with pytest.raises(EditingError, match="does not occur"):
        logical("intersect", lab, 9, 2)


@pytest.mark.parametrize("ndim", [2, 3])
def test_threshold_mask_and_paint(ndim):
    rng = np.random.default_rng(2)
    img = rng.normal(0, 100, (12, 13) if ndim == 2 else (6, 7, 8))
    lab = _labels(ndim)[tuple(slice(0, n) for n in img.shape)]
    assert np.array_equal(threshold(img, -50, 80), (img >= -50) & (img <= 80))
    assert np.array_equal(threshold(img, None, 10), img <= 10)
    assert np.array_equal(threshold(img, 10), img >= 10)
    out = threshold(img, -50, 80, labels=lab, value=7)
    inside = (img >= -50) & (img <= 80)
    assert np.array_equal(out == 7, inside & (lab == 0))
    assert np.array_equal(out[lab != 0], lab[lab != 0])
    over = threshold(img, -50, 80, labels=lab, value=2, overwrite=True)
    assert np.array_equal(over == 2, inside | (lab == 2))


def test_threshold_bad_arguments():
    img = np.zeros((4, 4, 4))
    with pytest.raises(EditingError, match="above high"):
        threshold(img, 5, 1)
    with pytest.raises(EditingError, match="low must be a number"):
        threshold(img, "soft")
    with pytest.raises(EditingError, match="needs labels"):
        threshold(img, 0, 1, value=3)
    with pytest.raises(EditingError, match=r"labels shape \(4, 4\) differs from the image shape \(4, 4, 4\)"):
        threshold(img, 0, 1, labels=np.zeros((4, 4), np.uint8), value=3)
