"""The Smoothing effect's size field says what its millimetres are for the chosen method: the
kernel's diameter for median / opening / closing ("kernel (mm)"), the Gaussian's sigma for
Gaussian and joint ("sigma (mm)", as tagcast.smooth documents σ = mm).  CT walk
(docs/walk-ct-tools.md, 'Left as found'): it read "kernel (mm)" for all five, while the line
under it said "sigma 1, 1, 1 voxels"."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import pytest
from tagcast.viewer.editor import smoothing

from tests.viewer.imgui_calls import calls_in_one_frame


def _size_field_label(ui, monkeypatch):
    """The visible label of the float field drawn at the size field's rectangle."""
    seen = [args[0] for args in calls_in_one_frame(ui, monkeypatch, "input_float")]
    shown = [s.split("##")[0] for s in seen if s.endswith("###smooth_mm")]
    assert len(shown) == 1, seen
    return shown[0]


@pytest.mark.parametrize("method, label, note", [
    ("median", "kernel (mm)", "kernel "), ("opening", "kernel (mm)", "kernel "),
    ("closing", "kernel (mm)", "kernel "), ("gaussian", "sigma (mm)", "sigma "),
    ("joint", "sigma (mm)", "sigma ")])
def test_the_size_field_is_labelled_by_what_it_is(make_ui, monkeypatch, method, label, note):
    ui = make_ui((1100, 900), tab="Edit")
    ui.click_widget("edit:tool:smoothing")
    smoothing.set_smoothing(ui.state, method=method, mm=4.0)
    assert _size_field_label(ui, monkeypatch) == label
    assert smoothing.kernel_note(ui.state)[0].startswith(note)   # the line under it agrees
