"""The 3D view's line under the mouse in a brick-cache scene names the object the user sees
there.  The pick hits a coarse (level-2) voxel, which takes an object any of its 4×4×4 level-0
voxels holds; the line read the level-0 voxel at that voxel's centre, which at the object's
surface often lies outside it — "no object" over a visible object (WALK4: 24 of 48 probes in
the real window).  Now it reads the hit voxel's level-0 block (off the UI thread) and names the
voxel of the hit object nearest the block's centre, with that voxel's own value.  Probes are
counted, never timed."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.viewer.editor.mouse import pick_voxel_3d  # noqa: E402
from tagcast.viewer.fine_levels import fine_levels  # noqa: E402

from tests.viewer.test_fine_slices import ROD, SHAPE, ui, zarr_image  # noqa: E402,F401
from tests.viewer.test_hover_reads_level_0 import hover_line  # noqa: E402
from tests.viewer.test_hover_reads_off_the_ui_thread import _Recording  # noqa: E402
from tests.waiting import HANG_S  # noqa: E402

SUFFIX = " (the object's voxel nearest the centre of the level-2 voxel the 3D view hit)"


def _label0(x, y, z) -> int:
    """Level-0 label of voxel (x, y, z) (the fixture's pattern: a ball of 3, a rod of 7)."""
    c = (np.array(SHAPE) - 1) / 2
    if (x, y) == ROD:
        return 7
    return 3 if ((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2) < 400 else 0


def _shown(text: str) -> tuple[int, ...]:
    return tuple(int(i) - 1 for i in text[len("3D: voxel ("):text.index(")")].split(", "))


@pytest.fixture
def view3d(ui):
    ui.frame_ui.slice_views.maximised = None
    ui.frame()
    return ui, fine_levels(ui.state), ui.frame_ui.view3d_rect


def test_every_probe_over_a_visible_object_names_that_object(view3d):
    ui, fine, v = view3d
    st = ui.state
    hits = right = centre_outside = 0
    for fx in np.linspace(0.44, 0.56, 7):           # over the ball's picture and around it
        for fy in np.linspace(0.33, 0.67, 7):
            x, y = round(v.x + fx * v.w), round(v.y + fy * v.h)     # whole pixels, as ImGui keeps them
            text = hover_line(ui, x, y)
            coarse = pick_voxel_3d(st, x - v.x, y - v.y, v.w, v.h)
            if coarse is None:
                assert text == "3D: no visible object under the mouse", text
                continue
            hits += 1
            obj = int(st.labels.values[st.labels.ids[tuple(coarse)]])
            lo = np.asarray(coarse) * fine.factor
            centre = np.minimum(lo + fine.factor // 2, fine.shape0 - 1)
            centre_outside += _label0(*centre) != obj       # what the line named before
            assert text.startswith("3D: voxel (") and text.endswith(SUFFIX), text
            ijk = _shown(text)
            value, label = fine.voxel(ijk)
            assert np.all(lo <= ijk) and np.all(np.array(ijk) < lo + fine.factor), (text, coarse)
            assert label == _label0(*ijk)                   # the file's truth, not the pattern's
            assert text == f"3D: voxel {tuple(i + 1 for i in ijk)}: {value:g}, label {obj}" + SUFFIX
            # the object's voxel nearest the centre: none of the block's is nearer
            block = [(a, b, c) for a in range(lo[0], lo[0] + 4) for b in range(lo[1], lo[1] + 4)
                     for c in range(lo[2], lo[2] + 4) if _label0(a, b, c) == obj]
            nearest = min(((np.array(p) - centre) ** 2).sum() for p in block)
            assert ((np.array(ijk) - centre) ** 2).sum() == nearest
            right += 1
    assert hits >= 20, hits                 # the ball fills the middle of the view
    assert right == hits
    assert centre_outside >= 3, centre_outside   # the scene has the surface probes that failed


def test_the_block_is_read_off_the_ui_thread_and_no_value_is_shown_before(view3d):
    ui, fine, v = view3d
    rec = _Recording(fine, hold=True)
    x, y = round(v.x + v.w / 2), round(v.y + v.h / 2)
    ui.mouse(x, y)
    ui.frame()
    first = ui.frame_ui.hover_shown
    coarse = pick_voxel_3d(ui.state, x - v.x, y - v.y, v.w, v.h)
    assert first == f"3D: level-2 voxel {tuple(int(i) + 1 for i in coarse)}: reading level 0…"
    assert ui.frame_ui.slices_pending               # the window keeps drawing meanwhile
    rec.gate.set()
    assert fine.wait_reads(HANG_S)
    ui.frame()
    assert ui.frame_ui.hover_shown.endswith(", label 3" + SUFFIX), ui.frame_ui.hover_shown
    assert rec.threads and not any(rec.threads)     # no file read on the UI thread


def test_a_block_that_cannot_be_read_is_said_for_its_voxel_and_not_read_again(view3d):
    ui, fine, v = view3d
    rec = _Recording(fine, fail=True)
    x, y = round(v.x + v.w / 2), round(v.y + v.h / 2)
    ui.mouse(x, y)
    ui.frame()
    assert fine.wait_reads(HANG_S)
    for _ in range(3):
        ui.frame()
    coarse = pick_voxel_3d(ui.state, x - v.x, y - v.y, v.w, v.h)
    assert ui.frame_ui.hover_shown.startswith(
        f"3D: level-2 voxel {tuple(int(i) + 1 for i in coarse)}: cannot read level 0")
    assert len(rec.threads) == 1 and not fine.reading   # tried once, not in a loop
