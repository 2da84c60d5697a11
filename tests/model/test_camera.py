"""Orbit camera: anatomical views look from where a clinician expects."""

import numpy as np
import pytest

from tagcast.model.camera import STANDARD_VIEWS, OrbitCamera
from tagcast.errors import TagcastError


def _project(cam, point, aspect=1.0):
    clip = cam.projection_matrix(aspect) @ cam.view_matrix() @ np.append(point, 1.0)
    return clip[:3] / clip[3]


@pytest.mark.parametrize("view, eye_axis", [("anterior", (0, 1, 0)), ("posterior", (0, -1, 0)),
                                             ("left", (-1, 0, 0)), ("right", (1, 0, 0)),
                                             ("superior", (0, 0, 1)), ("inferior", (0, 0, -1))])
def test_standard_views_put_the_eye_on_the_named_side(view, eye_axis):
    cam = OrbitCamera(radius=10.0)
    cam.set_view(view)
    direction = cam.eye() / np.linalg.norm(cam.eye())
    np.testing.assert_allclose(direction, eye_axis, atol=1e-9)


def test_anterior_view_shows_patient_left_on_screen_right_and_head_up():
    cam = OrbitCamera(radius=10.0)
    cam.set_view("anterior")
    left = _project(cam, np.array([-5.0, 0, 0]))   # patient's left is -x in RAS
    head = _project(cam, np.array([0, 0, 5.0]))
    assert left[0] > 0.1 and abs(left[1]) < 1e-9
    assert head[1] > 0.1


def test_superior_view_keeps_anterior_at_top():
    cam = OrbitCamera(radius=10.0)
    cam.set_view("superior")
    assert _project(cam, np.array([0, 5.0, 0]))[1] > 0.1


def test_framing_keeps_the_whole_volume_in_view():
    affine = np.diag([0.5, 0.5, 2.0, 1.0])
    cam = OrbitCamera.framing(affine, (100, 80, 30))
    for view in STANDARD_VIEWS:
        cam.set_view(view)
        for corner in np.array([[x, y, z] for x in (0, 50) for y in (0, 40) for z in (0, 60)], float):
            ndc = _project(cam, corner)
            assert np.all(np.abs(ndc[:2]) <= 1.0) and -1 <= ndc[2] <= 1


def test_orbit_clamps_elevation_and_wraps_azimuth():
    cam = OrbitCamera()
    cam.orbit(370, 200)
    assert cam.elevation == 90 and -180 <= cam.azimuth < 180
    with pytest.raises(TagcastError, match="unknown view"):
        cam.set_view("sideways")
