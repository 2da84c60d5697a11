"""The crosshair readout (the Slices tab's line) and a click in a slice view of a brick-cache
scene read level 0 from the file off the UI thread, as the line under the mouse does: no frame
reads a chunk.  Moving the crosshair into a chunk not read yet shows ``voxel (…): reading…``
until the reader thread brings it, then the voxel's own value and object; a click moves the
crosshair at once and selects the object it hit when its chunk arrives.  They read on the UI
thread (a chunk border crossed by a click, a wheel notch or a plane slider stalled that frame,
10-57 ms on a real CT).  Counted (chunk reads by thread), never timed."""

from __future__ import annotations

import threading

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.model.state import ViewerState  # noqa: E402
from tagcast.scene_open import open_scene  # noqa: E402
from tagcast.viewer import fine_levels as fine_levels_mod  # noqa: E402
from tagcast.viewer.actions import scene as scene_actions  # noqa: E402
from tagcast.viewer.fine_levels import fine_levels  # noqa: E402

from tests.viewer.test_fine_slices import BUDGET_MB, ROD, SHAPE, zarr_image  # noqa: E402,F401
from tests.waiting import HANG_S  # noqa: E402


@pytest.fixture
def ui(gl_ctx, zarr_image, tmp_path, monkeypatch):  # noqa: F811
    """The brick-cache scene (level 2 held, 32³ chunks) with the Slices tab open."""
    from tagcast.viewer.headless_ui import HeadlessUI

    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    st = ViewerState()
    scene_actions.show_opened(st, open_scene(zarr_image, budget_mb=BUDGET_MB, brick_cache=True))
    ui = HeadlessUI(st, (1100, 720), ctx=gl_ctx)
    ui.frame_ui.panel.tab = "Slices"
    ui.frame()
    yield ui
    ui.release()


@pytest.fixture
def reads(monkeypatch):
    """File chunk reads of the voxel readouts: the thread of each ("ui" for the main thread)."""
    seen = []
    real = fine_levels_mod._RecentChunks.get

    def get(self, reader, index):
        if not self.has(reader, index):
            seen.append("ui" if threading.current_thread() is threading.main_thread() else "reader")
        return real(self, reader, index)

    monkeypatch.setattr(fine_levels_mod._RecentChunks, "get", get)
    return seen


def _expected(ijk) -> str:
    """The readout of level-0 voxel ``ijk`` of test_fine_slices' image: a 0/1000 checkerboard in
    x, y; label 7 on the rod, 3 in the ball."""
    x, y, z = ijk
    value = ((x + y) % 2) * 1000
    c = (np.array(SHAPE) - 1) / 2
    obj = ("label 7" if (x, y) == ROD else
           "label 3" if ((np.array(ijk) - c) ** 2).sum() < 20 ** 2 else "no object")
    return f"voxel ({x + 1}, {y + 1}, {z + 1}): {value}, {obj}"


def _arrived(ui) -> None:
    assert fine_levels(ui.state).wait_reads(HANG_S), "the voxel reads did not finish"
    ui.frame()


def test_moving_the_crosshair_reads_no_chunk_in_a_frame(ui, reads):
    st = ui.state
    fine = fine_levels(st)
    tab = ui.frame_ui.panel.tabs["Slices"]
    _arrived(ui)
    fine.forget_cached()
    del reads[:]
    # one voxel in each of five chunks (32³), none read yet: the slider, a script, a wheel
    for ijk in ((ROD[0], ROD[1], 5), (47, 40, 31), (70, 40, 31), (47, 70, 40), (90, 75, 60)):
        fine.set_cursor(st, ijk)
        ui.frame()
        shown = "(" + ", ".join(str(i + 1) for i in ijk) + ")"
        assert tab.readout in (f"voxel {shown}: reading…", _expected(ijk)), tab.readout
        assert tab.readout_pending == tab.readout.endswith("reading…")
        assert ui.frame_ui.slices_pending or not tab.readout_pending   # the window keeps drawing
        _arrived(ui)
        assert tab.readout == _expected(ijk)
        assert not tab.readout_pending
    assert reads.count("ui") == 0 and reads.count("reader") >= 5, reads


def test_a_click_selects_its_object_when_the_chunk_arrives_never_in_the_frame(ui, reads):
    st = ui.state
    fine = fine_levels(st)
    _arrived(ui)
    fine.forget_cached()
    del reads[:]
    z = int(fine.cursor(st)[2])
    w, h = (int(fine.coarse_shape[n]) * fine.factor for n in (0, 1))
    r = ui.frame_ui.slice_rects["axial"]
    ui.click(r.x + (w - 1 - ROD[0] + 0.5) / w * r.w, r.y + (h - 1 - ROD[1] + 0.5) / h * r.h)
    assert tuple(fine.cursor(st)) == (ROD[0], ROD[1], z)        # the crosshair moved at once
    _arrived(ui)
    assert st.selection == {7}                  # the rod, which only level 0 holds there
    assert fine.pending_pick is None
    assert ui.frame_ui.panel.tabs["Slices"].readout == _expected((ROD[0], ROD[1], z))
    assert reads.count("ui") == 0 and reads.count("reader") >= 1, reads


def test_a_newer_click_replaces_one_still_waiting(ui):
    from tagcast.viewer.actions import slices as slices_actions

    st = ui.state
    fine = fine_levels(st)
    _arrived(ui)
    fine.forget_cached()
    w, h = (int(fine.coarse_shape[n]) * fine.factor for n in (0, 1))
    uv = lambda x, y: ((w - 1 - x + 0.5) / w, (h - 1 - y + 0.5) / h)   # noqa: E731
    slices_actions.pick_slice(st, "axial", *uv(*ROD), defer=True)
    slices_actions.pick_slice(st, "axial", *uv(90, 75), defer=True)   # background
    assert fine.pending_pick is None or fine.pending_pick[0][:2] == (90, 75)
    _arrived(ui)
    assert st.selection == set() and fine.pending_pick is None


def test_reading_is_drawn_in_characters_the_font_has(ui, monkeypatch):
    """The panel's font has no '…': the readout drew 'reading?' (WALK5; the line under the
    mouse too, now drawn through the same glyphs.on_screen).  Read at the ImGui calls: the
    readout is drawn 'voxel (…): reading...', the tab keeps the line itself."""
    from tests.viewer.imgui_calls import calls_in_one_frame

    st = ui.state
    fine = fine_levels(st)
    _arrived(ui)
    fine.forget_cached()
    fine.set_cursor(st, (90, 75, 60))
    wrapped = calls_in_one_frame(ui, monkeypatch, "text_wrapped")
    assert "voxel (91, 76, 61): reading..." in [a[0] for a in wrapped]
    assert not [a[0] for a in wrapped if "…" in str(a[0])]
    assert ui.frame_ui.panel.tabs["Slices"].readout == "voxel (91, 76, 61): reading…"
