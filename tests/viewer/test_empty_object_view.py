"""The editor's first object is empty: the 3D view keeps showing the scan (it went black) until
an object has voxels, then shows the tagged picture (pixels of the headless frame)."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.model.state import ViewerState
from tagcast.viewer.actions import scene
from tagcast.viewer.editor import objects

from tests.viewer.test_actions import synthetic_scene
from tests.viewer.test_editor import SIZE


@pytest.fixture
def ui(gl_ctx, tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    from tagcast.viewer.headless_ui import HeadlessUI

    st = ViewerState()
    vol, _labels, _lut = synthetic_scene()
    scene.load_scene(st, vol)                      # a scan, no labels yet
    h = HeadlessUI(st, SIZE, ctx=gl_ctx)
    h.frame()
    yield h
    h.release()


def _lit_pixels_in_3d(ui) -> int:
    img = ui.frame()
    v = ui.frame_ui.view3d_rect
    part = img[int(v.y):int(v.y + v.h), int(v.x):int(v.x + v.w), :3].astype(int)
    background = np.median(part.reshape(-1, 3), axis=0)
    return int((np.abs(part - background).sum(axis=2) > 30).sum())


def test_the_scan_stays_visible_after_new_object_until_it_has_voxels(ui):
    st = ui.state
    scan_only = _lit_pixels_in_3d(ui)
    assert scan_only > 1000                        # the scan is drawn
    objects.create_object(st, "first")             # labels now exist, all empty
    assert st.labels is not None and not st.labels.ids.any()
    assert _lit_pixels_in_3d(ui) > 0.5 * scan_only  # still the scan, not a black view
