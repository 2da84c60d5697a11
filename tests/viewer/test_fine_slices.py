"""Slice views of a brick-cache scene at the resolution the screen needs (viewer.fine_slices,
viewer.fine_levels): a pattern only level 0 holds shows in a zoomed slice view once its plane is
read (the coarse picture until then, "pending" in the header), picking and the crosshair readout
give level-0 values, scrolling steps level-0 planes, and the editor refuses to edit the coarse
labels in one line."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.errors import TagcastError  # noqa: E402
from tagcast.io.zarr_io import write_ome_zarr  # noqa: E402
from tagcast.model.labels import labels_from_array  # noqa: E402
from tagcast.model.state import ViewerState  # noqa: E402
from tagcast.model.volume import Volume  # noqa: E402
from tagcast.scene_open import open_scene  # noqa: E402
from tagcast.viewer.actions import render_settings  # noqa: E402
from tagcast.viewer.actions import scene as scene_actions  # noqa: E402
from tagcast.viewer.actions import slices as slices_actions  # noqa: E402
from tagcast.viewer.editor import tools  # noqa: E402
from tagcast.viewer.fine_levels import fine_levels  # noqa: E402

from tests.waiting import HANG_S  # noqa: E402

SHAPE = (96, 80, 64)
BUDGET_MB = 2.0          # level 0 does not fit: the brick cache, the state at level 2
ROD = (10, 10)           # a one-voxel column of label 7 along z (x, y)
SIZE = (800, 600)


def _write(folder):
    x, y, z = np.meshgrid(*[np.arange(n) for n in SHAPE], indexing="ij")
    lab = np.zeros(SHAPE, np.uint8)
    c = (np.array(SHAPE) - 1) / 2
    lab[((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2) < 20 ** 2] = 3
    lab[ROD[0], ROD[1], :] = 7
    # a checkerboard of single voxels in x and y: every coarser level averages it to one grey
    data = (((x + y) % 2) * 1000).astype(np.int16)
    aff = np.diag([0.8, 0.8, 1.0, 1.0])
    vol = Volume(data, (0.8, 0.8, 1.0), aff, path="ct.nii")
    write_ome_zarr(folder, vol, labels_from_array(lab, affine=aff, spacing=(0.8, 0.8, 1.0)),
                   chunks=32, n_levels=3)
    return folder


@pytest.fixture(scope="module")
def zarr_image(tmp_path_factory):
    return _write(tmp_path_factory.mktemp("fine") / "img.ome.zarr")


@pytest.fixture
def ui(gl_ctx, zarr_image):
    from tagcast.viewer.headless_ui import HeadlessUI

    st = ViewerState()
    scene_actions.show_opened(st, open_scene(zarr_image, budget_mb=BUDGET_MB, brick_cache=True))
    render_settings.set_setting(st, shading=False)
    st.show_crosshair = False
    st.show_overlay = False
    st.window, st.level = 1000.0, 500.0            # 0 black, 1000 white
    ui = HeadlessUI(st, SIZE, ctx=gl_ctx)
    st.panel_visible = False
    ui.frame_ui.slice_views.maximised = "axial"     # the whole window: level 0 on screen
    yield ui
    ui.release()


def _settle(ui):
    """Frames until no plane read is pending (counted, not timed)."""
    for _ in range(10):
        ui.frame()
        ui.frame_ui.slice_planes.wait()
        if ui.frame_ui.slice_planes.pending == 0:
            return ui.frame()
    raise AssertionError("slice planes still pending")


def _pixel(ui, rgb, col, row):
    """The screen pixel at the centre of level-0 picture pixel (row, col) of the axial view."""
    fine = fine_levels(ui.state)
    r = ui.frame_ui.slice_rects["axial"]
    w = fine.coarse_shape[0] * fine.factor
    h = fine.coarse_shape[1] * fine.factor
    return rgb[int(r.y + (row + 0.5) / h * r.h), int(r.x + (col + 0.5) / w * r.w), :3].astype(int)


def test_the_state_is_coarse_and_the_slice_view_shows_level_0(ui):
    st = ui.state
    fine = fine_levels(st)
    assert fine is not None and fine.level >= 1
    assert st.volume.data.shape != SHAPE
    first = ui.frame()
    header = ui.frame_ui.slice_headers["axial"]
    assert "level 0 pending" in header, header       # the coarse picture until the plane arrives
    coarse = [_pixel(ui, first, c, 40) for c in range(30, 38)]
    rgb = _settle(ui)
    assert ui.frame_ui.slice_headers["axial"].endswith("· level 0")
    fine_px = [_pixel(ui, rgb, c, 40) for c in range(30, 38)]
    # level 0's checkerboard: neighbouring pixels black and white; the coarse picture one grey
    assert all(abs(int(a[0]) - int(b[0])) > 200 for a, b in zip(fine_px, fine_px[1:]))
    assert max(p[0] for p in coarse) - min(p[0] for p in coarse) < 20
    assert ui.frame_ui.slice_planes.reads >= 1


def test_each_view_reads_the_coarsest_level_its_pixels_need_and_no_finer(ui):
    from tagcast.viewer.fine_slices import wanted_level

    st = ui.state
    fine = fine_levels(st)
    planes = ui.frame_ui.slice_planes
    planes.begin_frame(st)
    w, h = (fine.coarse_shape[n] * fine.factor for n in (0, 1))   # level-0 voxels of the picture
    assert [wanted_level(fine, "axial", (0, 0, w / s, h / s)) for s in (1, 2, 4, 8, 64)] == \
        [0, 1, 2, 2, 2]                               # never coarser than the state's level 2
    assert wanted_level(fine, "axial", (0, 0, w / 2, h / 2), (2.0, 2.0)) == 0   # HiDPI pixels
    assert wanted_level(fine, "axial", (0, 0, w / 2, h)) == 0      # the finer need of the two axes
    reads = planes.reads
    small = (0, 0, w / 4, h / 4)                      # a level-2 voxel per pixel: the coarse picture
    assert planes.tile(ui.ctx, st, "axial", small, small) is None
    assert planes.pending == 0
    planes.end_frame()
    assert planes.reads == reads


def test_picking_and_the_readout_give_level_0_values(ui):
    st = ui.state
    fine = fine_levels(st)
    _settle(ui)
    z = int(fine.cursor(st)[2])
    w, h = (int(fine.coarse_shape[n]) * fine.factor for n in (0, 1))
    # the rod's voxel and its right neighbour: at the coarse level both are in a rod voxel
    for x, expect in ((ROD[0], 7), (ROD[0] + 1, None)):
        col, row = w - 1 - x, h - 1 - ROD[1]
        r = ui.frame_ui.slice_rects["axial"]
        ui.click(r.x + (col + 0.5) / w * r.w, r.y + (row + 0.5) / h * r.h)
        assert tuple(fine.cursor(st)) == (x, ROD[1], z)
        assert fine.wait_reads(HANG_S)       # the click's object comes with its chunks, a frame
        ui.frame()
        assert st.selection == ({expect} if expect else set())
        assert st.labels.values[st.labels.ids[tuple(st.cursor)]] == 7   # the coarse voxel has it
    from tagcast.viewer.tabs.slices import crosshair_readout

    text = crosshair_readout(st, "")
    assert text == f"voxel ({ROD[0] + 2}, {ROD[1] + 1}, {z + 1}): 1000, no object", text
    # the API's pick: (u, v) of the picture
    value = slices_actions.pick_slice(st, "axial", (w - 1 - ROD[0] + 0.5) / w, (h - 1 - ROD[1] + 0.5) / h)
    assert value == 7 and crosshair_readout(st, "").endswith("label 7")


def test_scrolling_steps_level_0_planes_and_the_header_counts_them(ui):
    st = ui.state
    fine = fine_levels(st)
    _settle(ui)
    z = int(fine.cursor(st)[2])
    slices_actions.scroll_slice(st, "axial", 1)       # the view draws level 0: one level-0 plane
    assert int(fine.cursor(st)[2]) == z + 1
    assert st.cursor[2] == (z + 1) // fine.factor
    _settle(ui)
    assert ui.frame_ui.slice_headers["axial"].startswith(f"axial {z + 2}/{SHAPE[2]}")
    slices_actions.set_plane(st, "axial", 1)
    assert int(fine.cursor(st)[2]) == 0 and st.cursor[2] == 0


def test_the_brush_refuses_to_edit_the_coarse_labels_in_one_line(ui):
    st = ui.state
    before = st.labels.ids.copy()
    tools.set_tool(st, "paint")
    with pytest.raises(TagcastError, match="brick-cache view") as err:
        tools.press(st, (2, 2, 2), plane_axis=2)
    assert "\n" not in str(err.value) and "--no-brick-cache" in str(err.value)
    ui.frame()
    r = ui.frame_ui.slice_rects["axial"]
    ui.click(r.x + r.w / 2, r.y + r.h / 2)             # a paint click in the slice view
    assert st.error is not None and "editing is off" in st.error
    assert np.array_equal(st.labels.ids, before) and st.history.undo_stack == []


def test_a_big_plane_part_is_read_coarser_first_and_both_are_kept(ui, monkeypatch):
    from tagcast.viewer import fine_slices

    monkeypatch.setattr(fine_slices, "PREVIEW_PIXELS", 0)      # every part counts as big here
    monkeypatch.setattr(fine_slices, "PREVIEW_LEVELS", 1)      # level 1: finer than the state's 2
    _settle(ui)
    st = ui.state
    z = int(fine_levels(st).cursor(st)[2])
    kept = {(k.level, k.index) for k in ui.frame_ui.slice_planes._planes if k.view == "axial"}
    assert {(0, z), (1, z >> 1)} <= kept
    assert ui.frame_ui.slice_headers["axial"].endswith("· level 0")


def test_values_the_state_table_lacks_are_drawn_as_background():
    from tagcast.viewer.fine_slices import compact

    values = np.array([0, 3, 7])
    for dtype in (np.uint8, np.int16, np.int32):
        raw = np.array([[0, 3, 5], [7, 9, 3]], dtype)
        assert compact(raw, values).tolist() == [[0, 1, 0], [2, 0, 1]]


def test_region_statistics_on_the_coarse_level_say_so_and_the_ruler_is_level_0s(ui):
    """A drawn box's statistics are the coarse level's while it is drawn, and say so (level 0's
    after the drag: test_viewer2_region_level0); the ruler's ends are
    continuous positions, so its mm are the same measured on level 0's grid: no note."""
    from tagcast.model import measure
    from tagcast.viewer.slice_tools import Measurement

    tools_ = ui.frame_ui.slice_views
    st = ui.state
    fine = fine_levels(st)
    z = int(st.cursor[2])
    box = Measurement("box", "axial", z, (1.0, 1.0), (5.0, 6.0))
    tools_._measure(st, box)
    assert box.text.endswith(f"(level {fine.level}: an estimate)"), box.text   # level 0: after the drag
    ruler = Measurement("ruler", "axial", z, (1.3, 2.0), (17.6, 9.25))
    tools_._measure(st, ruler)
    assert "level" not in ruler.text, ruler.text
    # the same two picture points on level 0's grid: through RAS mm into level-0 voxels
    shape = st.volume.data.shape[:3]
    ends = [st.volume.affine @ np.r_[measure.slice_point_to_voxel("axial", *p, z, shape), 1.0]
            for p in (ruler.p0, ruler.p1)]
    level0 = [np.linalg.solve(fine.affine0, e)[:3] for e in ends]
    assert ruler.mm == pytest.approx(measure.distance_mm(fine.affine0, *level0), rel=1e-9)
    assert ruler.text == f"{ruler.mm:.1f} mm"


def test_a_plane_that_cannot_be_read_is_said_once_and_the_coarse_picture_stays(ui, monkeypatch):
    from tagcast.viewer import fine_slices

    def broken(*_):
        raise TagcastError("cannot read level 0 (a chunk is corrupt)")

    monkeypatch.setattr(fine_slices, "read_planes", broken)
    for _ in range(4):
        ui.frame()
        ui.frame_ui.slice_planes.wait()
    planes = ui.frame_ui.slice_planes
    assert planes.reads == 1 and planes.pending == 0           # asked once, not every frame
    assert "cannot read a finer slice plane" in ui.state.error
    assert not ui.frame_ui.slice_headers["axial"].endswith("pending")   # nothing more coming


def test_a_threshold_preview_keeps_the_coarse_pictures_it_is_drawn_into(ui):
    from tagcast.viewer.editor import threshold

    st = ui.state
    _settle(ui)
    assert ui.frame_ui.slice_headers["axial"].endswith("· level 0")
    tools.set_tool(st, "threshold")
    threshold.set_threshold(st, low=500, high=2000, preview=True)
    ui.frame()
    assert ui.frame_ui.slice_headers["axial"].endswith(f"· level {fine_levels(st).level}")
    with pytest.raises(TagcastError, match="editing is off"):
        threshold.apply_threshold(st, 3)


def test_a_big_part_reads_the_next_planes_of_the_scroll_in_the_same_block(ui, monkeypatch):
    from tagcast.viewer import fine_slices

    monkeypatch.setattr(fine_slices, "PREVIEW_PIXELS", 0)      # every part counts as big here
    monkeypatch.setattr(fine_slices, "AHEAD", 4)
    st = ui.state
    fine = fine_levels(st)
    slices_actions.set_plane(st, "axial", 33)                 # plane index 32: a 32-chunk's first
    _settle(ui)
    planes = ui.frame_ui.slice_planes
    reads = planes.reads
    for n in range(1, 4):                                      # the three planes read with it
        slices_actions.scroll_slice(st, "axial", 1)
        ui.frame()
        assert planes.pending == 0 and planes.reads == reads, n   # no read: at hand already
        assert ui.frame_ui.slice_headers["axial"] == f"axial {33 + n}/{SHAPE[2]} · level 0"
    slices_actions.scroll_slice(st, "axial", 1)               # the fifth: a new read
    ui.frame()
    assert planes.pending == 1 or planes.reads == reads + 1
    _settle(ui)
    assert int(fine.cursor(st)[2]) == 36


def test_an_image_without_labels_shows_and_reads_level_0_too(gl_ctx, tmp_path):
    from tagcast.viewer.headless_ui import HeadlessUI
    from tagcast.viewer.tabs.slices import crosshair_readout

    x, y, z = np.meshgrid(*[np.arange(n) for n in SHAPE], indexing="ij")
    vol = Volume((((x + y) % 2) * 1000).astype(np.int16), (0.8, 0.8, 1.0), np.diag([0.8, 0.8, 1.0, 1.0]))
    write_ome_zarr(tmp_path / "grey.ome.zarr", vol, None, chunks=32, n_levels=3)
    st = ViewerState()
    scene_actions.show_opened(st, open_scene(tmp_path / "grey.ome.zarr", budget_mb=0.5, brick_cache=True))
    fine = fine_levels(st)
    assert fine is not None and st.labels is None
    st.show_crosshair, st.window, st.level = False, 1000.0, 500.0
    ui = HeadlessUI(st, SIZE, ctx=gl_ctx)
    try:
        st.panel_visible = False
        ui.frame_ui.slice_views.maximised = "axial"
        rgb = _settle(ui)
        px = [_pixel(ui, rgb, c, 40) for c in range(30, 36)]
        assert all(abs(int(a[0]) - int(b[0])) > 200 for a, b in zip(px, px[1:]))
        fine.set_cursor(st, (11, 10, 5))
        assert crosshair_readout(st, "") == f"voxel (12, 11, 6): {float(((11 + 10) % 2) * 1000):g}"
        assert slices_actions.pick_slice(st, "axial", 0.5, 0.5) is None
    finally:
        ui.release()
