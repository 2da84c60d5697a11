"""Scissors against a hand-made region (slice view and camera); statistics against numpy."""

import math

import numpy as np
import pytest
from tagcast.segmentation.editing import EditingError, object_stats, scissors, stats_csv

SQUARE = [(2, 2), (2, 6.5), (6.5, 6.5), (6.5, 2)]   # covers voxel centres 2..6 in both axes


def _full(shape=(6, 10, 12)):
    lab = np.zeros(shape, np.uint8)
    lab[:, :, :6] = 1
    lab[:, :, 6:] = 2
    return lab


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_slice_view_cut_through_every_slice_and_one_slice(axis):
    lab = _full((9, 10, 11))
    region = np.zeros(lab.shape, bool)
    sl = [slice(2, 7)] * 3
    sl[axis] = slice(None)
    region[tuple(sl)] = True
    assert np.array_equal(scissors(lab, SQUARE, axis=axis) == 0, region)
    assert np.array_equal(scissors(lab, SQUARE, axis=axis, operation="erase_outside") == 0, ~region)
    only1 = scissors(lab, SQUARE, axis=axis, value=1)
    assert np.array_equal(only1 == 0, region & (lab == 1)) and (only1[lab == 2] == 2).all()
    sl[axis] = 4
    one = np.zeros(lab.shape, bool)
    one[tuple(sl)] = True
    assert np.array_equal(scissors(lab, SQUARE, axis=axis, index=4) == 0, one)


def test_fill_inside_and_outside_take_background_only():
    lab = np.zeros((4, 10, 10), np.uint8)
    lab[:, 3, 3] = 5
    out = scissors(lab, SQUARE, axis=0, operation="fill_inside", value=9)
    assert (out[:, 2:7, 2:7] == 9).sum() == 4 * 24 and (out[:, 3, 3] == 5).all()
    assert (scissors(lab, SQUARE, axis=0, operation="fill_inside", value=9, overwrite=True)[:, 3, 3] == 9).all()
    outside = scissors(lab, SQUARE, axis=0, operation="fill_outside", value=9)
    assert (outside[:, 0, :] == 9).all() and (outside[:, 2:7, 2:7] == 0).sum() == 4 * 24


def test_orthographic_camera_equals_the_slice_view():
    lab = _full()
    proj = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])   # screen x = j, y = k
    assert np.array_equal(scissors(lab, SQUARE, projection=proj), scissors(lab, SQUARE, axis=0))
    mvp = np.eye(4)[[1, 2, 0, 3]]          # a 4×4 matrix: its x, y and w rows are used
    assert np.array_equal(scissors(lab, SQUARE, projection=mvp), scissors(lab, SQUARE, axis=0))


def test_perspective_camera_cuts_a_cone():
    lab = np.ones((20, 21, 21), np.uint8)
    # a pinhole 10 voxels in front of slice 0 on the axis (j, k) = (10, 10): x = (j-10)/(i+10)
    proj = np.array([[0, 1, 0, -10], [0, 0, 1, -10], [1, 0, 0, 10.0]])
    tri = [(-0.23, -0.23), (0.23, -0.23), (0.23, 0.23), (-0.23, 0.23)]   # no voxel on an edge
    out = scissors(lab, tri, projection=proj)
    i, j, k = np.indices(lab.shape)
    x, y = (j - 10) / (i + 10), (k - 10) / (i + 10)
    want = (np.abs(x) < 0.23) & (np.abs(y) < 0.23)
    assert np.array_equal(out == 0, want)
    assert (out[0] == 0).sum() < (out[-1] == 0).sum()          # wider far from the eye


def test_scissors_bad_arguments():
    lab = _full()
    with pytest.raises(EditingError, match="either axis"):
        scissors(lab, SQUARE)
    with pytest.raises(EditingError, match=r"\(N, 2\)"):
        scissors(lab, [(1, 2), (3, 4)], axis=0)
    with pytest.raises(EditingError, match="needs value"):
        scissors(lab, SQUARE, axis=0, operation="fill_inside")
    with pytest.raises(EditingError, match="index must be a slice 0 … 5"):
        scissors(lab, SQUARE, axis=0, index=6)
    with pytest.raises(EditingError, match="3×4 or 4×4"):
        scissors(lab, SQUARE, projection=np.eye(3))


def test_stats_against_numpy():
    rng = np.random.default_rng(0)
    lab = rng.choice(np.array([0, 2, 5, 40], np.int16), size=(8, 9, 10))
    img = rng.normal(100, 30, lab.shape)
    sp = (0.5, 1.25, 2.0)
    rows = object_stats(lab, img, spacing=sp, surface=False)
    assert [r.value for r in rows] == [2, 5, 40]
    for r in rows:
        sel = img[lab == r.value]
        assert r.voxels == sel.size
        assert r.volume_ml == pytest.approx(sel.size * 1.25 / 1000)
        assert (r.mean, r.sd, r.min, r.max) == pytest.approx((sel.mean(), sel.std(), sel.min(), sel.max()))
        assert math.isnan(r.surface_mm2)
    no_image = object_stats(lab, spacing=sp, surface=False)
    assert all(math.isnan(r.mean) for r in no_image) and [r.voxels for r in no_image] == [r.voxels for r in rows]


def test_surface_area_of_a_sphere_and_a_box():
    n, r = 40, 12.0
    z, y, x = np.mgrid[:n, :n, :n]
    ball = ((z - 19.5) ** 2 + (y - 19.5) ** 2 + (x - 19.5) ** 2) <= r * r
    (s,) = object_stats(ball.astype(np.uint8))
    assert 1.0 < s.surface_mm2 / (4 * math.pi * r * r) < 1.1   # measured 1.081: the staircase
    faces = sum(np.abs(np.diff(np.pad(ball, 1).astype(int), axis=a)).sum() for a in range(3))
    assert s.surface_mm2 < 0.8 * faces
    box = np.zeros((10, 12, 14), np.uint8)
    box[2:6, 2:8, 2:12] = 1
    (b,) = object_stats(box, spacing=(2.0, 1.0, 1.0))
    exact = 2 * (8 * 6 + 8 * 10 + 6 * 10)       # 8 × 6 × 10 mm
    assert 0.88 * exact < b.surface_mm2 < exact  # measured 0.906: edges and corners are cut


def test_csv_has_one_row_per_object():
    lab = np.zeros((4, 4, 4), np.uint8)
    lab[0, 0, 0] = 1
    lab[1:3, 1:3, 1:3] = 7
    text = stats_csv(object_stats(lab, np.ones(lab.shape)), {7: "liver, left"})
    lines = text.splitlines()
    assert lines[0] == "value,name,voxels,volume_ml,mean,sd,min,max,surface_mm2"
    assert lines[1].startswith("1,,1,0.001,1,0,1,1,")
    assert lines[2].startswith('7,"liver, left",8,0.008,1,0,1,1,')
    assert len(lines) == 3


def test_stats_bad_arguments():
    with pytest.raises(EditingError, match=r"image shape \(2, 2, 2\) differs from the labels shape \(4, 4, 4\)"):
        object_stats(np.zeros((4, 4, 4), np.uint8), np.zeros((2, 2, 2)))


@pytest.mark.parametrize("dtype", [np.uint8, np.int32, bool])
def test_stats_per_box_equal_numpy_on_strided_input(dtype):
    rng = np.random.default_rng(5)
    top = {bool: 2, np.uint8: 6, np.int32: 2 ** 30}[dtype]     # values beyond find_objects' table
    lab = rng.integers(0, top, (9, 10, 11)).astype(dtype)
    if dtype is np.int32:
        lab = np.where(lab % 3 == 0, 0, lab % 5 + 2 ** 29)
    lab = lab[::-1, :, ::-1]                        # a strided view, as a flipped scan gives
    img = rng.normal(1e4, 3, lab.shape)             # large mean, small SD: precision matters
    rows = object_stats(lab, img, surface=False)
    for r in rows:
        sel = img[lab == r.value]
        assert r.voxels == sel.size
        assert (r.mean, r.sd, r.min, r.max) == pytest.approx((sel.mean(), sel.std(), sel.min(), sel.max()),
                                                             rel=1e-12, abs=1e-9)


def test_the_rasterised_outline_answers_as_the_exact_test():
    from skimage.measure import points_in_poly
    from tagcast.segmentation.editing._scissors import _ScreenMask

    rng = np.random.default_rng(1)
    t = np.linspace(0, 2 * np.pi, 150, endpoint=False)
    rad = 1.0 + 0.3 * np.sin(7 * t) + rng.normal(0, 0.03, t.size)
    pts = np.stack([rad * np.cos(t), rad * np.sin(t)], 1)      # NDC-sized: the grid scales
    xy = rng.uniform(-1.5, 1.5, (100_000, 2))
    xy[:500] = pts[rng.integers(0, len(pts), 500)]              # points on the outline's corners
    assert np.array_equal(_ScreenMask(pts).contains(xy), points_in_poly(xy, pts))
