"""Ruler and region statistics (tagcast.model.measure) against numbers worked out by hand."""

import numpy as np
import pytest

from tagcast.model import measure, slices
from tagcast.model.camera import OrbitCamera
from tagcast.model.labels import labels_from_array
from tagcast.model.volume import Volume


def test_distance_honours_anisotropic_spacing_and_rotation():
    assert measure.distance_mm(np.eye(4), (0, 0, 0), (3, 4, 0)) == pytest.approx(5.0)
    aff = np.diag([2.0, 2.0, 3.0, 1.0])
    assert measure.distance_mm(aff, (0, 0, 0), (0, 0, 2)) == pytest.approx(6.0)
    assert measure.distance_mm(aff, (1, 0, 0), (1, 3, 0)) == pytest.approx(6.0)
    rot = np.eye(4)
    rot[:2, :2] = [[0, -1], [1, 0]]
    assert measure.distance_mm(rot @ aff, (0, 0, 0), (0, 0, 2)) == pytest.approx(6.0)


def test_statistics_of_known_values():
    s = measure.statistics(np.array([1, 2, 3, 4], np.int16), 0.5, units="HU")
    assert (s.voxels, s.ml, s.mean, s.min, s.max) == (4, 2.0, 2.5, 1.0, 4.0)
    assert s.sd == pytest.approx(np.sqrt(1.25))
    assert s.text() == "4 voxels, 2.00 mL, mean 2.5 ± 1.1 HU (min 1, max 4)"
    assert measure.statistics(np.array([]), 1.0).text() == "empty region"


def _scene():
    n = 20
    data = np.zeros((n, n, n), np.int16)
    lab = np.zeros((n, n, n), np.uint8)
    lab[2:6, 3:8, 4:10] = 5                 # 4·5·6 = 120 voxels
    data[2:6, 3:8, 4:10] = np.arange(120).reshape(4, 5, 6)
    aff = np.diag([2.0, 2.0, 2.5, 1.0])
    vol = Volume(data, (2.0, 2.0, 2.5), aff, metadata={"units": "HU"})
    return vol, labels_from_array(lab, affine=aff, spacing=(2.0, 2.0, 2.5))


def test_object_statistics_and_bounds():
    vol, labels = _scene()
    s = measure.object_statistics(vol, labels, 5)
    assert s.voxels == 120 and s.ml == pytest.approx(120 * 10.0 / 1000)
    assert (s.mean, s.min, s.max) == (59.5, 0.0, 119.0) and s.units == "HU"
    lo, hi = measure.object_bounds(labels, [5])
    assert lo.tolist() == [2, 3, 4] and hi.tolist() == [5, 7, 9]


def test_box_and_circle_masks_count_the_pixels_inside():
    assert measure.box_mask((10, 10), (2, 3), (4, 7)).sum() == 3 * 5
    assert measure.box_mask((10, 10), (4, 7), (2, 3)).sum() == 15            # either corner order
    c = measure.circle_mask((21, 21), (10, 10), (10, 13))                     # radius 3 px
    assert c.sum() == 29 and c[10, 13] and not c[10, 14]
    # round in mm: rows twice as long as columns -> half as many rows inside
    e = measure.circle_mask((21, 21), (10, 10), (10, 14), pixel_mm=(2.0, 1.0))
    rows = np.nonzero(e.any(1))[0]
    assert rows.max() - rows.min() + 1 == 5 and e[10].sum() == 9


def test_slice_region_statistics_read_the_plane_shown():
    vol, labels = _scene()
    view, index = "axial", 6
    img = slices.extract(vol.data, view, index)
    mask = img != 0
    s = measure.slice_region_statistics(vol, view, index, mask)
    assert s.voxels == int(mask.sum()) and s.mean == pytest.approx(float(img[mask].mean()))


def test_slice_point_to_voxel_inverts_the_slice_layout():
    shape = (7, 9, 11)
    for view in slices.VIEWS:
        for row, col in ((0, 0), (3, 2), (5, 6)):
            index = 4
            expect = slices.slice_to_voxel(view, row, col, index, shape)
            rows, cols = slices.shape_of(shape, view)
            if row < rows and col < cols:
                assert tuple(measure.slice_point_to_voxel(view, row, col, index, shape)) == expect


def test_surface_point_finds_where_the_ray_enters_the_object():
    n = 40
    idx = np.stack(np.mgrid[:n, :n, :n], -1).astype(float)
    lab = (np.linalg.norm(idx - 19.5, axis=-1) < 10).astype(np.uint8) * 4
    labels = labels_from_array(lab, affine=np.eye(4), spacing=(1, 1, 1))
    cam = OrbitCamera.framing(np.eye(4), lab.shape)          # anterior: looking along -y
    o, d = measure.pixel_ray(cam, 50, 50, 100, 100)
    p = measure.surface_point(labels, np.eye(4), o, d, 4)
    assert p is not None
    assert np.linalg.norm(p - 19.5) == pytest.approx(10.0, abs=0.8)   # on the ball's surface
    assert p[1] > 19.5                                                # on the side facing the eye
    o2, d2 = measure.pixel_ray(cam, 2, 2, 100, 100)
    assert measure.surface_point(labels, np.eye(4), o2, d2, 4) is None
