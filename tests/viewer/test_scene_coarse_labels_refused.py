"""A saved scene whose image is an OME-Zarr and whose labels are its full-resolution
``.seg.nrrd``, opened where level 0 does not fit the GPU budget, shows level 1 WITHOUT the brick
cache.  The editor used to paint that level freely and only Save scene was refused, so the
edits could go nowhere the image takes back (BRICKEDIT, session 8).  Now the first stroke is
refused with one line that says why and what to do, the Edit tab says it before a tool is
tried, and what the line advises works: the budget it names opens level 0, where painting and
saving work as before; 'tagcast convert' puts the labels into an OME-Zarr that opens through
the brick cache, where 'Edit region here' edits level 0."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import re

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.errors import TagcastError  # noqa: E402
from tagcast.io import load_labels, load_volume  # noqa: E402
from tagcast.io.zarr_io import labels_path  # noqa: E402
from tagcast.model.state import ViewerState  # noqa: E402
from tagcast.scene_file import open_scene_file, write_scene  # noqa: E402
from tagcast.viewer.actions import popup  # noqa: E402
from tagcast.viewer.actions.scene_file import save_scene, show_scene  # noqa: E402
from tagcast.viewer.editor import state as es  # noqa: E402
from tagcast.viewer.editor import tools  # noqa: E402

from tests.viewer.test_refine_viewer import _write  # noqa: E402

LEVEL1 = (48, 40, 32)
REFUSED = ("editing is off in this view: its labels are level 1 (48×40×32) of the 96×80×64 "
           "labels file s.seg.nrrd")


@pytest.fixture(autouse=True)
def _own_config(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))    # no user's recent files


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """A scene of a 96×80×64 OME-Zarr (3 levels) with its labels as s.seg.nrrd."""
    folder = tmp_path_factory.mktemp("coarse_labels")
    image = _write(folder / "img.ome.zarr")
    vol = load_volume(str(image))
    labels = load_labels(str(labels_path(image)), like=vol)
    return write_scene(folder / "s.tagcast.json", volume=vol, labels=labels)


def _viewer(path, budget_mb):
    st = ViewerState()
    show_scene(st, *open_scene_file(path, budget_mb=budget_mb))
    return st


def _stroke(st):
    """A paint stroke of object 3 as the mouse sends it (errors go to the popup)."""
    tools.set_tool(st, "paint")
    es.set_value(st, 3)
    for p in [(2, 2, 4), (3, 2, 4), (4, 2, 4)]:
        popup.report(st, tools.press if p == (2, 2, 4) else tools.move, p, plane_axis=2)
    popup.report(st, tools.end_stroke)


def test_the_first_stroke_on_a_coarse_scene_is_refused_in_one_line(scene):
    st = _viewer(scene, 1)
    assert st.volume.data.shape == LEVEL1 and st.multiscale is None    # no brick cache
    before = st.labels.ids.copy()
    _stroke(st)
    line = st.error
    assert line is not None and "\n" not in line and line.startswith(REFUSED), line
    assert "--gpu-budget" in line and "tagcast convert img.ome.zarr --labels s.seg.nrrd" in line
    assert np.array_equal(st.labels.ids, before) and st.history.undo_stack == []
    with pytest.raises(TagcastError, match=re.escape(REFUSED)):
        tools.paint_stroke(st, [(5, 5, 5)], plane_axis=2)
    assert np.array_equal(st.labels.ids, before)


def test_the_budget_the_line_names_opens_level_0_where_paint_and_save_work(scene, tmp_path):
    st = _viewer(scene, 1)
    _stroke(st)
    budget = float(re.search(r"--gpu-budget (\d+) or more", st.error).group(1))
    st = _viewer(scene, budget)                                   # what the line says to do
    assert st.volume.data.shape == (96, 80, 64)
    before = st.labels.ids.copy()
    _stroke(st)
    assert st.error is None, st.error
    assert not np.array_equal(st.labels.ids, before) and len(st.history.undo_stack) == 1
    written = save_scene(st, tmp_path / "again")
    opened, _ = open_scene_file(written)
    assert int(opened.labels.original()[2:5, 2, 4].min()) == 3    # the stroke was kept


def test_the_convert_the_line_names_gives_a_scene_with_an_edit_region(scene, tmp_path):
    from tagcast.cli.main import main
    from tagcast.scene_open import open_scene
    from tagcast.viewer.actions import scene as scene_actions
    from tagcast.viewer.fine_levels import edit_refusal, fine_levels

    folder = os.path.dirname(scene)
    out = tmp_path / "NEW.ome.zarr"
    assert main(["convert", os.path.join(folder, "img.ome.zarr"), "--labels",
                 os.path.join(folder, "s.seg.nrrd"), "-o", str(out)]) == 0
    st = ViewerState()
    scene_actions.show_opened(st, open_scene(out, budget_mb=1, brick_cache=True))
    assert fine_levels(st) is not None                  # the brick cache: 'Edit region here'
    assert "'Edit region here'" in edit_refusal(st)


def test_the_edit_tab_says_it_before_a_tool_is_tried(gl_ctx, scene):
    from tagcast.viewer.headless_ui import HeadlessUI

    ui = HeadlessUI(_viewer(scene, 1), (1100, 720), ctx=gl_ctx)
    try:
        ui.frame_ui.panel.tab = "Edit"
        ui.frame()
        ui.frame()
        tab = ui.frame_ui.panel.tabs["Edit"]
        assert tab.notice is not None and tab.notice.startswith(REFUSED)
        assert ui.frame_ui.panel.rects["edit:off"][3] <= ui.frame_ui.panel.rects["edit:tool:paint"][1]
    finally:
        ui.release()
