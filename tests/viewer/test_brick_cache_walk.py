"""What a new user met in the brick-cache view of a big OME-Zarr (WALK, session 3), as the panel
shows it: the Edit tab said nothing until a stroke was refused in a popup — the refusal now
stands at the top of the tab; the crosshair readout of an unnamed object read ``label 7 label 7``
(the value, then the default name that repeats it) — now ``label 7``."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.model.state import ViewerState  # noqa: E402
from tagcast.scene_open import open_scene  # noqa: E402
from tagcast.viewer.actions import scene as scene_actions  # noqa: E402
from tagcast.viewer.fine_levels import fine_levels  # noqa: E402

from tests.viewer.test_fine_slices import BUDGET_MB, ROD, zarr_image  # noqa: E402, F401


@pytest.fixture
def ui(gl_ctx, zarr_image, tmp_path, monkeypatch):  # noqa: F811
    from tagcast.viewer.headless_ui import HeadlessUI

    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    st = ViewerState()
    scene_actions.show_opened(st, open_scene(zarr_image, budget_mb=BUDGET_MB, brick_cache=True))
    assert fine_levels(st) is not None
    ui = HeadlessUI(st, (1100, 720), ctx=gl_ctx)
    yield ui
    ui.release()


def test_the_edit_tab_says_editing_is_off_before_a_tool_is_tried(ui):
    ui.frame_ui.panel.tab = "Edit"
    ui.frame()
    ui.frame()
    tab = ui.frame_ui.panel.tabs["Edit"]
    assert tab.notice is not None and tab.notice.startswith("editing is off in the brick-cache view")
    notice = ui.frame_ui.panel.rects["edit:off"]
    tools_row = ui.frame_ui.panel.rects["edit:tool:paint"]
    assert notice[3] <= tools_row[1]              # above the tool buttons


def test_the_edit_tab_has_no_notice_in_an_ordinary_scene(make_ui):
    ui = make_ui((1100, 720), tab="Edit")
    ui.frame()
    assert ui.frame_ui.panel.tabs["Edit"].notice is None
    assert "edit:off" not in ui.frame_ui.panel.rects


def test_the_readout_names_an_unnamed_object_once(ui):
    from tagcast.viewer.tabs.slices import crosshair_readout

    st = ui.state
    fine = fine_levels(st)
    fine.set_cursor(st, (ROD[0], ROD[1], 20))      # the one-voxel rod of label 7 (level 0 only)
    text = crosshair_readout(st)
    assert text.endswith(", label 7"), text
    assert st.lut.entries[7].name == "label 7"     # the default name the readout no longer repeats


@pytest.mark.parametrize("button", ["edit:keep_largest", "edit:split", "edit:remove_small"])
def test_an_islands_button_is_refused_before_the_pieces_are_looked_for(ui, button, monkeypatch):
    """Keep largest said 'finding the pieces of 3...' and searched the coarse labels in the
    background (as for the 4 GB file's level 3); only its result was refused."""
    from tagcast.viewer.editor import islands
    from tagcast.viewer.editor import state as es

    monkeypatch.setattr(islands, "BACKGROUND_VOXELS", 0)     # on a thread, as a big level's

    st = ui.state
    ui.frame_ui.panel.tab = "Edit"
    ui.frame()
    es.set_value(st, 3)
    ui.frame()
    before = st.labels.ids.copy()
    ui.click_widget(button)
    assert st.error is not None and st.error.startswith("editing is off in the brick-cache view")
    assert st.editor.islands_job is None and "finding the pieces" not in (st.status or "")
    assert (st.labels.ids == before).all() and st.history.undo_stack == []


def test_the_statistics_say_which_level_their_voxels_are(ui, tmp_path):
    """The Stats table of the 4 GB file counted level-3 voxels (2 372 605 for the body) under
    'voxels' with no word of it; the status line now says the level and its voxels' size while
    level 0 is measured (viewer.level0_stats), then that the table is level 0's."""
    from tagcast.viewer.editor import statistics

    from tests.waiting import HANG_S

    st = ui.state
    fine = fine_levels(st)
    rows = statistics.compute_stats(st)
    f = fine.factor
    assert st.status == (f"statistics of 2 objects (on level {fine.level}, whose voxels are "
                         f"{f}×{f}×{f} of the file's; measuring full resolution...)")
    assert sum(r.voxels for r in rows) == int((st.labels.ids > 0).sum())   # coarse voxels
    o = statistics.lt.options(st, statistics.Tool.STATISTICS, statistics.StatsOptions)
    assert o.level0.wait(HANG_S) and o.level0.error is None
    statistics.export_csv(st, str(tmp_path / "s.csv"))
    assert st.status.endswith("(measured on level 0, the file's full resolution)")
    level0 = fine.label_readers[0].read(tuple(slice(0, n) for n in fine.shape0))
    assert sum(r.voxels for r in o.rows) == int((level0 > 0).sum())        # the file's voxels


def test_the_objects_table_says_its_ml_are_the_coarse_levels(ui):
    """The Objects tab's mL were the state's coarse level's (the shared CT's liver 1121 mL at
    level 1 against 1043 mL in the file), said under the table; they are now counted on level 0
    (tests/viewer/test_objects_ml_level0.py: an estimate, said so, until then)."""
    from tagcast.viewer import level0_volumes

    ui.frame_ui.panel.tab = "Objects"
    ui.frame()
    assert level0_volumes.count_for(ui.state).wait(120)
    ui.frame()
    assert "objects:count" in ui.frame_ui.panel.rects
    assert ui.frame_ui.panel.tabs["Objects"].count_line == "2 of 2 objects (mL counted on level 0)"


def test_no_level_note_in_an_ordinary_scene(make_ui):
    ui = make_ui((800, 500), tab="Objects")
    assert ui.frame_ui.panel.tabs["Objects"].count_line == "2 of 2 objects"
