"""Smoothing: each method against scipy on the object's mask; joint leaves no gaps or overlaps."""

import numpy as np
import pytest
from scipy import ndimage as ndi
from tagcast.segmentation.editing import EditingError, smooth
from tagcast.segmentation.editing._validate import ball


def _rough(ndim, seed=0):
    rng = np.random.default_rng(seed)
    shape = (30, 30) if ndim == 2 else (20, 22, 24)
    lab = np.zeros(shape, np.uint8)
    core = tuple(slice(4, n - 4) for n in shape)
    lab[core] = 2
    lab[(rng.random(shape) < 0.06)] = 2           # speckle outside
    lab[core][rng.random(lab[core].shape) < 0.06] = 0   # holes inside
    lab[tuple(slice(0, 3) for _ in shape)] = 8     # another object
    return lab


@pytest.mark.parametrize("ndim", [2, 3])
@pytest.mark.parametrize("method", ["median", "opening", "closing", "gaussian"])
def test_methods_against_scipy_on_the_mask(ndim, method):
    lab = _rough(ndim)
    obj = lab == 2
    fp = ball(1.5, (1.0,) * ndim)
    ref = {"median": lambda: ndi.median_filter(obj.astype(np.uint8), footprint=fp, mode="mirror") > 0,
           "opening": lambda: ndi.binary_opening(obj, structure=fp, border_value=1) & obj,
           "closing": lambda: ndi.binary_closing(np.pad(obj, 4), structure=fp)[(slice(4, -4),) * ndim] | obj,
           "gaussian": lambda: ndi.gaussian_filter(obj.astype(float), 3.0, mode="mirror") > 0.5}[method]()
    out = smooth(lab, 2, method=method, mm=3.0)
    assert np.array_equal(out == 2, ref & (lab != 8))
    assert np.array_equal(out == 8, lab == 8)
    assert not np.array_equal(out, lab)


def test_median_removes_speckle_and_fills_holes():
    lab = _rough(3)
    out = smooth(lab, 2, method="median", mm=3.0)
    core = (slice(6, 14), slice(6, 16), slice(6, 18))
    assert (out[core] == 2).all()                       # holes inside filled
    outside = np.ones(lab.shape, bool)
    outside[2:18, 2:20, 2:22] = False
    assert not (out[outside] == 2).any()                # speckle outside gone


def test_kernel_in_mm_on_anisotropic_voxels():
    lab = np.zeros((9, 30, 30), np.uint8)
    lab[:, 5:25, 5:25] = 1
    lab[:, 14, 5:25] = 0        # a 1-voxel groove (1 mm in y)
    closed_fine = smooth(lab, 1, method="closing", mm=3.0, spacing=(3.0, 1.0, 1.0))
    assert (closed_fine[:, 14, 6:24] == 1).all()
    closed_coarse = smooth(lab, 1, method="closing", mm=3.0, spacing=(1.0, 4.0, 1.0))
    assert not closed_coarse[:, 14, 10].any()            # 4 mm voxels: the kernel is one voxel in y


def test_value_none_smooths_every_object_without_moving_into_others():
    lab = _rough(3)
    lab[15:20, 16:22, 16:24] = 5
    out = smooth(lab, method="median", mm=3.0)
    assert np.array_equal(out == 2, smooth(lab, 2, method="median", mm=3.0) == 2)
    changed = out != lab
    assert not (changed & (lab != 0) & (out != 0)).any()   # no voxel goes from one object to another


def test_joint_has_no_gaps_or_overlaps_where_objects_touch():
    rng = np.random.default_rng(3)
    lab = np.zeros((16, 24, 24), np.uint8)
    lab[:, 2:22, 2:12] = 1
    lab[:, 2:22, 12:22] = 4
    wiggle = rng.random((16, 20)) < 0.5                 # a ragged interface
    lab[:, 2:22, 11][wiggle] = 4
    lab[:, 2:22, 12][~wiggle] = 1
    out = smooth(lab, method="joint", mm=1.5)
    interior = ndi.binary_erosion(lab != 0, iterations=3)
    assert not (out[interior] == 0).any()               # no gap opened between the objects
    assert set(np.unique(out)) == {0, 1, 4}
    sep = smooth(lab, 1, method="gaussian", mm=1.5)
    sep = smooth(sep, 4, method="gaussian", mm=1.5)
    assert (sep[interior] == 0).sum() > 0               # one by one, gaps do open
    assert abs(int((out == 1).sum()) - int((lab == 1).sum())) < 0.05 * (lab == 1).sum()


def test_bad_arguments():
    lab = _rough(3)
    with pytest.raises(EditingError, match="method 'blur'"):
        smooth(lab, 2, method="blur")
    with pytest.raises(EditingError, match="all objects together"):
        smooth(lab, 2, method="joint")
    with pytest.raises(EditingError, match="positive"):
        smooth(lab, 2, mm=0)
