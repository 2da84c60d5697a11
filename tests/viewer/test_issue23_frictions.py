"""Issue 23: the walkthrough's frictions, each clicked, typed or scrolled through the headless UI
(``make_ui`` in conftest.py: the whole viewer drawn into an EGL framebuffer)."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest

from tests.viewer.test_actions import synthetic_scene


def _three_objects():
    """The synthetic scene with a third object (9 'rib') beside the liver and the lesion."""
    from tagcast.model.labels import labels_from_array

    vol, labels, lut = synthetic_scene()
    data = labels.original()
    data[30:40, 8:14, 4:10] = 9
    lab = labels_from_array(data, affine=labels.affine, spacing=labels.spacing)
    lut.entries[9] = type(lut.entries[3])(9, "rib", (0.0, 0.0, 1.0, 1.0))
    return vol, lab, lut


def _visible(ui):
    return {v: ui.state.lut.entry(v).visible for v in (3, 7, 9)}


def test_unsolo_brings_back_only_what_was_shown_before_the_solo(make_ui):
    ui = make_ui((1280, 800), scene=_three_objects(), shading=True)
    ui.click_widget("visible:9")                 # hide the rib
    assert _visible(ui) == {3: True, 7: True, 9: False}
    ui.click_widget("solo:3")                    # the liver alone
    assert _visible(ui) == {3: True, 7: False, 9: False}
    ui.click_widget("solo:3")                    # solo again: as before the solo, rib hidden
    assert _visible(ui) == {3: True, 7: True, 9: False}
    ui.click_widget("solo:3")
    ui.click_widget("visible:7")                 # a visibility change after the solo ...
    ui.click_widget("visible:7")
    ui.click_widget("solo:3")                    # ... and the solo memory is not trusted
    assert _visible(ui) == {3: True, 7: True, 9: True}
