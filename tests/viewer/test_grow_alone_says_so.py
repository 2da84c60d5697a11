"""A Grow from one object's seeds alone says what happened (WALK, session 4): under Xvfb, on the
shared CT with no labels, New object, three liver strokes and Grow turned every voxel of the
volume — air, spine, spleen — into liver, and the panel said only "grow preview: 1 object:
Accept or Discard".  Nothing grows against a lone object (no background seeds, no other
object's), so its front takes every free voxel; the panel now says so under Grow, in the warning
colour, and the status line says what to do.  Background seeds then re-grow it as usual."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.io import load_labels, load_volume
from tagcast.viewer.actions import slices as slices_actions
from tagcast.viewer.editor import state as es

from tests.viewer.test_editor import _slice_xy
from tests.waiting import HANG_S

LIVER = 5          # TotalSegmentator's liver: only places the strokes


def _warning_pixels(img, rect) -> int:
    """Pixels of the panel's warning colour (orange text) inside ``rect``."""
    x0, y0, x1, y1 = (int(round(v)) for v in rect)
    part = img[y0:y1, x0:x1, :3].astype(int)
    r, g, b = part[..., 0], part[..., 1], part[..., 2]
    return int(((r > 200) & (g > 140) & (g < 215) & (b < 110)).sum())


@pytest.fixture
def ct_ui(make_ui, totalseg_dir):
    vol = load_volume(str(totalseg_dir / "example_ct_sm.nii.gz"))
    truth = load_labels(str(totalseg_dir / "example_seg.nii.gz"), like=vol).original()
    ui = make_ui((1100, 900), scene=(vol, None, None), tab="Edit")
    return ui, truth


def _drag(ui, a, b, k):
    pa, pb = _slice_xy(ui, "axial", (*a, k)), _slice_xy(ui, "axial", (*b, k))
    ui.drag(*pa, *pb, steps=4)


def _settle(ui):
    """Frames until no grow runs and the preview shows the last one (the live re-grow's exact
    follow-up included)."""
    for _ in range(40):
        job = ui.state.editor.job
        if job is not None and not job.wait(HANG_S):
            raise AssertionError("grow did not finish")
        ui.frame()
        job = ui.state.editor.job
        if job is not None and job.done and job.taken:
            ui.frame()
            job = ui.state.editor.job
            if job.done and job.taken:
                return ui.frame()
    raise AssertionError("the grow did not settle")


def test_a_grow_of_one_object_alone_says_it_took_every_voxel(ct_ui):
    ui, truth = ct_ui
    st = ui.state
    ui.click_widget("edit:new")                     # object 1, the seed target
    value = st.editor.value
    k = int(np.median(np.nonzero(truth == LIVER)[2]))
    slices_actions.set_cursor(st, (61, 50, k))
    ui.click_widget("edit:tool:seeds")
    es.set_brush(st, radius_mm=4.5)
    inside = np.argwhere(truth[:, :, k] == LIVER)
    a, b = inside[len(inside) // 3], inside[2 * len(inside) // 3]
    _drag(ui, a, b, k)
    ui.click_widget("edit:grow")
    img = _settle(ui)

    grown = st.labels.original()
    assert (grown == value).mean() > 0.99          # what the user saw: the whole volume liver
    assert "took every free voxel" in st.status and "Background seeds" in st.status
    assert _warning_pixels(img, ui.frame_ui.panel.rects["edit:preview_hint"]) > 20
    assert st.editor.preview.alone == value

    # background seeds around it (air outside the body, the spine): the live re-grow competes
    es.editor(st).seed_value = es.BACKGROUND_SEED
    _drag(ui, (5, 5), (20, 5), k)
    _drag(ui, (61, 75), (61, 80), k)
    img = _settle(ui)
    grown = st.labels.original()
    assert (grown == value).mean() < 0.9
    assert "took every free voxel" not in st.status
    assert _warning_pixels(img, ui.frame_ui.panel.rects["edit:preview_hint"]) == 0
    assert st.editor.preview.alone is None
