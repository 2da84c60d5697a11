"""Threshold's live preview can be seen over the chosen object itself.  The preview tinted the
in-range voxels in the chosen object's colour, so over that object (a user thresholding the
liver's range with the liver chosen, to add what the strokes missed) the tint moved its pixels
by ΔE00 9.1 here, the walk-9 "hard to tell apart" level (note10).  The preview is now drawn towards the object's colour
or towards black/white, whichever is farther from the pixel under it, and its border is outlined
at full strength; the window's pixels are measured with the preview on and off."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.model.distinct_colour import delta_e00, srgb_to_lab
from tagcast.viewer.actions import slices as slices_actions
from tagcast.viewer.editor import state as es
from tagcast.viewer.editor import threshold, tools

from tests.viewer.test_editor import _slice_xy, ui  # noqa: F401

#: "told apart at a glance": twice the walk's "hard to tell apart" pair (ΔE00 9.0, walk 9)
SEEN_DE00 = 18.0


def _de(a, b) -> float:
    return float(delta_e00(srgb_to_lab(np.asarray(a[:3], float) / 255),
                           srgb_to_lab(np.asarray(b[:3], float) / 255)))


def _px(img, ui, ijk):  # noqa: F811
    x, y = _slice_xy(ui, "axial", ijk)
    return img[int(y), int(x)].astype(int)


@pytest.fixture
def frames(ui):  # noqa: F811
    """The axial slice through the liver box (label 3, 60 HU) in the body (40 HU), liver
    chosen, Threshold 35 … 70 (body and liver in range): the window with the preview, then
    with the Navigate tool (no preview)."""
    st = ui.state
    slices_actions.set_cursor(st, (16, 20, 20))
    es.set_value(st, 3)
    tools.set_tool(st, "threshold")
    threshold.set_threshold(st, low=35, high=70)
    shown = ui.frame()
    tools.set_tool(st, "navigate")
    plain = ui.frame()
    return shown, plain


def test_the_preview_is_seen_over_the_chosen_object_itself(ui, frames):  # noqa: F811
    shown, plain = frames
    inside_liver = (12, 16, 20)              # label 3, in 3's colour (off the crosshair)
    before, after = _px(plain, ui, inside_liver), _px(shown, ui, inside_liver)
    assert _de(before, after) >= SEEN_DE00, (before, after)


def test_the_preview_is_seen_over_the_scan_and_stays_in_the_objects_colour_there(ui, frames):  # noqa: F811
    shown, plain = frames
    body = (36, 16, 20)                      # 40 HU, no label: grey under the preview
    before, after = _px(plain, ui, body), _px(shown, ui, body)
    assert _de(before, after) >= SEEN_DE00, (before, after)
    liver = np.round(np.asarray(ui.state.entry(3).rgba[:3]) * 255)
    # towards the liver's colour: closer to it than the plain pixel was
    assert np.linalg.norm(after[:3] - liver) < np.linalg.norm(before[:3] - liver) - 30


def test_the_range_is_outlined_where_it_ends(ui, frames):  # noqa: F811
    """The body's edge (40 HU against the −1000 HU air): the last in-range voxel is drawn at
    full strength (the liver's own colour over the grey scan), more than the tint inside; the
    first out-of-range voxel beside it is unchanged."""
    shown, plain = frames
    st = ui.state
    grey = st.volume.data[:, :, 20]
    j = 16                                   # off the crosshair (j = 20)
    edge_i = max(i for i in range(grey.shape[0]) if 35 <= grey[i, j] <= 70)
    last, inner, out = (edge_i, j, 20), (edge_i - 3, j, 20), (edge_i + 1, j, 20)
    liver = np.round(np.asarray(st.entry(3).rgba[:3]) * 255)
    assert (_px(shown, ui, last)[:3] == liver).all()      # grey under it: the liver's colour
    outline = _de(_px(plain, ui, last), _px(shown, ui, last))
    assert outline >= SEEN_DE00 and outline > _de(_px(plain, ui, inner), _px(shown, ui, inner)) + 3
    assert (_px(plain, ui, out) == _px(shown, ui, out)).all()


def test_preview_colours_never_fall_on_the_pixel_under_them():
    """Any object colour over any pixel (a grid of RGB): the tint moves it by at least
    alpha / 2 of the object colour's distance to its counter colour (black or white)."""
    grid = np.stack(np.meshgrid(*[np.arange(0, 256, 17)] * 3, indexing="ij"), -1).reshape(-1, 3)
    for rgb in [(255, 220, 0), (43, 61, 38), (128, 128, 128), (0, 0, 0), (190, 0, 50)]:
        ink = threshold.preview_colours(grid, rgb)
        moved = threshold.PREVIEW_ALPHA * np.linalg.norm(ink - grid, axis=1)
        gap = np.linalg.norm(np.asarray(rgb, float) - threshold.counter_colour(rgb))
        assert moved.min() >= threshold.PREVIEW_ALPHA * gap / 2 - 1e-6, rgb
