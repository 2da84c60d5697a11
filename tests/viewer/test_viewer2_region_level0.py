"""A box's or circle's statistics drawn in a slice of a brick-cache scene are level 0's, as the
Edit tab's table is (session 10): measured on a thread after the drag, the coarse level's shown
until then and said to be an estimate, and no frame waits for the read.  Before, they stayed
the coarse level's and said "(level L)": on a one-voxel checkerboard of 0 and 1000 a level-2 box
read min 500, max 500 (note10)."""

from __future__ import annotations

import threading

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.model import measure, slices  # noqa: E402
from tagcast.viewer import level0_region  # noqa: E402
from tagcast.viewer.fine_levels import fine_levels  # noqa: E402

from tests.viewer.test_fine_slices import SHAPE, ui, zarr_image  # noqa: E402,F401
from tests.waiting import HANG_S  # noqa: E402


def _level0_data():
    """The file's level 0, as test_fine_slices writes it (a checkerboard of 0 and 1000)."""
    x, y, _ = np.meshgrid(*[np.arange(n) for n in SHAPE], indexing="ij")
    return (((x + y) % 2) * 1000).astype(np.int16)


def _screen(ui, p):  # noqa: F811
    """Window position of coarse picture position p (row, col) in the axial view."""
    r = ui.frame_ui.slice_rects["axial"]
    rows, cols = slices.shape_of(ui.state.volume.data.shape[:3], "axial")
    return r.x + (p[1] + 0.5) / cols * r.w, r.y + (p[0] + 0.5) / rows * r.h


def _draw(ui, kind, p0, p1):  # noqa: F811
    """Choose the tool and drag it in the axial view from p0 to p1 (coarse picture positions)."""
    views = ui.frame_ui.slice_views
    views.set_tool(ui.state, kind)
    ui.frame()
    ui.drag(*_screen(ui, p0), *_screen(ui, p1), steps=4)
    ui.frame()
    return views.region


def test_a_box_is_measured_on_level_0_after_the_drag(ui):  # noqa: F811
    st = ui.state
    fine = fine_levels(st)
    m = _draw(ui, "box", (2, 3), (6, 9))
    assert m is not None and m.kind == "box" and m.level0 is not None
    assert m.level0.wait(HANG_S)
    assert ui.frame_ui.slice_views.poll_level0(st)
    # the same box on level 0: the level-0 voxels of the coarse voxels it holds
    f, (xc, yc, _) = fine.factor, st.volume.data.shape[:3]
    r0, c0 = (int(round(v)) for v in m.p0)
    r1, c1 = (int(round(v)) for v in m.p1)
    xs = sorted(xc - 1 - c for c in (c0, c1))
    ys = sorted(yc - 1 - r for r in (r0, r1))
    z0 = int(fine.cursor(st)[2])
    part = _level0_data()[xs[0] * f:(xs[1] + 1) * f, ys[0] * f:(ys[1] + 1) * f, z0]
    expect = measure.statistics(part, measure.voxel_ml((0.8, 0.8, 1.0)), units=m.stats.units)
    assert m.stats.voxels == expect.voxels == part.size
    assert (m.stats.min, m.stats.max) == (0.0, 1000.0)        # the coarse level read 500, 500
    assert m.stats.mean == pytest.approx(expect.mean, abs=1e-9)
    assert m.stats.sd == pytest.approx(expect.sd, abs=1e-9)
    assert m.stats.ml == pytest.approx(expect.ml, rel=1e-12)
    assert m.text == expect.text() + " (level 0)"


def test_a_circle_is_the_same_circle_on_level_0s_finer_raster(ui):  # noqa: F811
    st = ui.state
    fine = fine_levels(st)
    m = _draw(ui, "circle", (10, 12), (10, 17))          # 5 coarse pixels: 5 × 4 × 0.8 = 16 mm
    coarse = m.stats
    assert m.level0.wait(HANG_S) and ui.frame_ui.slice_views.poll_level0(st)
    radius = 5 * fine.factor * 0.8
    area_mm2 = m.stats.voxels * 0.8 * 0.8
    assert area_mm2 == pytest.approx(np.pi * radius ** 2, rel=0.02)
    assert abs(coarse.voxels * (0.8 * fine.factor) ** 2 - np.pi * radius ** 2) > \
        abs(area_mm2 - np.pi * radius ** 2)                   # level 0's circle is rounder
    assert (m.stats.min, m.stats.max) == (0.0, 1000.0)
    assert m.text.endswith(" (level 0)")


def test_no_frame_waits_for_the_level_0_read(ui, monkeypatch):  # noqa: F811
    """The read held on a gate: frames go on, the line says the coarse figures are an estimate
    and how far level 0 is; once the gate opens the level-0 figures replace them."""
    gate, entered = threading.Event(), threading.Event()
    real = level0_region.measure_region0

    def held(*args, **kw):
        entered.set()
        gate.wait(HANG_S)
        return real(*args, **kw)

    monkeypatch.setattr(level0_region, "measure_region0", held)
    st = ui.state
    fine = fine_levels(st)
    m = _draw(ui, "box", (2, 3), (6, 9))
    assert entered.wait(HANG_S)
    for _ in range(3):
        ui.frame()
        ui.frame_ui.slice_views.poll_level0(st)
    assert m.level0.result is None and not gate.is_set()       # three frames drawn meanwhile
    assert m.text.endswith(f" (level {fine.level}: an estimate; measuring level 0... 0 %)"), m.text
    assert m.stats.max == 500.0                                 # the coarse level's, for now
    gate.set()
    assert m.level0.wait(HANG_S)
    ui.frame_ui.slice_views.poll_level0(st)
    assert m.text.endswith(" (level 0)") and m.stats.max == 1000.0


def test_a_new_drawing_stops_the_earlier_read(ui, monkeypatch):  # noqa: F811
    gate = threading.Event()
    real = level0_region.measure_region0

    def held(*args, progress=None, **kw):
        gate.wait(HANG_S)
        return real(*args, progress=progress, **kw)

    monkeypatch.setattr(level0_region, "measure_region0", held)
    first = _draw(ui, "box", (2, 3), (6, 9))
    second = _draw(ui, "box", (4, 4), (8, 8))
    assert second is not first and first.level0._cancelled
    gate.set()
    assert first.level0.wait(HANG_S) and second.level0.wait(HANG_S)
    assert first.level0.result is None and second.level0.result is not None
