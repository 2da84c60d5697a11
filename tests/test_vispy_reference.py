"""vispy comparator: runs tiny headless, and its camera matches ours on screen."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks import vispy_reference as V

pytestmark = pytest.mark.slow  # vispy is a test dependency (the bench extra): no skip when absent


def test_frame_times_tiny():
    g = np.linspace(-1, 1, 64, dtype=np.float32)
    x, y, z = np.meshgrid(g, g, g, indexing="ij")
    data = np.exp(-(x * x + y * y + z * z) * 6).astype(np.float32)
    res = V.vispy_frame_times(data, size=(64, 64), frames=2, azimuths=[0, 90], elevation=10)
    assert res["frames"] == 2 and len(res["wall_ms"]) == 2 and len(res["cpu_ms"]) == 2
    assert res["size"] == [64, 64] and res["shape"] == [64, 64, 64]
    assert res["wall_ms_median"] > 0 and res["cpu_ms_median"] > 0
    assert res["method"] == "translucent" and res["relative_step_size"] == 1.0


def _blob_volume(shape, centre):
    g = np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), -1)
    return (np.sum((g - np.array(centre)) ** 2, -1) <= 9).astype(np.float32)


@pytest.mark.parametrize("azimuth, elevation", [(0, 0), (90, 0), (30, 20), (180, 90)])
def test_blob_lands_where_our_camera_projects_it(azimuth, elevation):
    from tagcast.model.camera import OrbitCamera

    shape, centre = (48, 40, 32), (38, 12, 24)           # off-centre, anisotropic spacing
    affine = np.diag([1.0, 1.5, 2.0, 1.0])
    w, h = 96, 64
    img = V.vispy_image(_blob_volume(shape, centre), size=(w, h), azimuth=azimuth,
                        elevation=elevation, affine=affine, clim=(0, 1))
    assert img.shape == (h, w, 4) and img.dtype == np.uint8
    lum = img[..., :3].astype(float).sum(-1)
    rows, cols = np.nonzero(lum > 0.5 * lum.max())
    cam = OrbitCamera.framing(affine, shape, azimuth=azimuth, elevation=elevation, fov=30)
    clip = cam.projection_matrix(w / h) @ cam.view_matrix() @ (affine @ np.array([*centre, 1.0]))
    ndc = clip[:3] / clip[3]
    want_col, want_row = (ndc[0] + 1) / 2 * w - 0.5, (1 - ndc[1]) / 2 * h - 0.5   # pixel-centre index
    assert abs(cols.mean() - want_col) < 1.0 and abs(rows.mean() - want_row) < 1.0


def test_bad_volume_is_reported():
    with pytest.raises(RuntimeError, match="must be 3D"):
        V.vispy_image(np.zeros((4, 4), np.float32), size=(16, 16))


def test_transfer_function_table_samples_our_tf_over_clim():
    pts = [(100.0, 0, 0, 0, 0), (200.0, 1.0, 0.5, 0.0, 0.8)]
    tab = V.transfer_function_table(pts, (0.0, 300.0), n=4)       # values 0, 100, 200, 300
    np.testing.assert_allclose(tab, [[0, 0, 0, 0], [0, 0, 0, 0], [1, 0.5, 0, 0.8], [1, 0.5, 0, 0.8]])


def test_our_baseline_and_vispy_frame_the_demo_alike(gl_ctx):
    # same volume, view and transfer function: the two pictures must nearly coincide
    from tagcast.renderer import renderer as render
    from tagcast.model.camera import OrbitCamera
    from tagcast.model.render_settings import RenderSettings, transfer_function_for_range
    from tagcast.assets.demo import load_demo

    vol, lab, lut = load_demo(48, cache=False)
    lo, hi = vol.value_range()
    cam = OrbitCamera.framing(vol.affine, vol.data.shape, azimuth=30, elevation=10, fov=30)
    ours = render.render_image(vol, lab, lut, cam, RenderSettings(mode="baseline", shading=False),
                               size=(64, 64), ctx=gl_ctx)
    table = V.transfer_function_table(transfer_function_for_range(lo, hi), (lo, hi))
    theirs = V.vispy_image(vol.data, size=(64, 64), azimuth=30, elevation=10, clim=(lo, hi),
                           cmap=table, affine=vol.affine)
    a = ours[..., :3].astype(float).mean(-1)
    b = theirs[..., :3].astype(float).mean(-1)
    assert (a > 10).sum() > 500
    # measured: 0.37 grey levels at the same view; 3.2 when vispy is turned by only 10 degrees
    assert np.abs(a - b).mean() < 1.5
