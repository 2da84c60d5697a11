"""The headless viewer the panel tests click through: one factory, sizes and scenes per test file."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import pytest


@pytest.fixture
def make_ui(gl_ctx, tmp_path, monkeypatch):
    """``make_ui(size, scene=None, shading=False, tab=None)``: a HeadlessUI on the shared EGL
    context showing ``scene`` ((volume, labels, lut); the synthetic scene by default), with the
    user's config folder in ``tmp_path`` (recent files do not leak between tests); released at
    the end of the test."""
    from tagcast.model.state import ViewerState
    from tagcast.viewer.actions import render_settings
    from tagcast.viewer.actions import scene as scene_actions
    from tagcast.viewer.headless_ui import HeadlessUI

    from tests.viewer.test_actions import synthetic_scene

    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    made = []

    def make(size=(800, 500), *, scene=None, shading: bool = False, tab: str | None = None):
        state = ViewerState()
        scene_actions.load_scene(state, *(scene if scene is not None else synthetic_scene()))
        if not shading:
            render_settings.set_setting(state, shading=False)   # flat colours: exact pixel checks
        ui = HeadlessUI(state, size, ctx=gl_ctx)
        made.append(ui)
        if tab is not None:
            ui.frame_ui.panel.tab = tab
            ui.frame()
        ui.frame()
        return ui

    yield make
    for ui in made:
        ui.release()


@pytest.fixture
def shared_ct_edit_ui(make_ui, totalseg_dir):
    """``shared_ct_edit_ui(size=(1280, 900), value=None)``: the shared CT (example_ct_sm, 3 mm
    voxels) with its organ labels and the totalseg LUT, in the Edit tab, ``value`` the chosen
    object — the scene the Xvfb walks of the editor tools were made on."""
    from tagcast.io import load_labels, load_volume
    from tagcast.model.lut_files import preset_lut
    from tagcast.viewer.editor import state as es

    def make(size=(1280, 900), *, value: int | None = None):
        vol = load_volume(str(totalseg_dir / "example_ct_sm.nii.gz"))
        labels = load_labels(str(totalseg_dir / "example_seg.nii.gz"), like=vol)
        ui = make_ui(size, scene=(vol, labels, preset_lut("totalseg")), tab="Edit")
        if value is not None:
            es.set_value(ui.state, value)
        return ui

    return make
