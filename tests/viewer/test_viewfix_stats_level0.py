"""The Edit tab's statistics in a brick-cache scene are measured on level 0 (the file's full
resolution), on a thread: the table first shows the shown level's figures with 'measuring full
resolution (level 0)... N %', then level 0's, equal to ``object_stats`` of the file's level-0
arrays, with 'measured on level 0'.  Before, the table was level L's and only said so (note9,
'Editor and viewer'): a level-2 ball's voxels, mL and min/max were not the file's."""

from __future__ import annotations

import os
import threading

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import math

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.errors import TagcastError  # noqa: E402
from tagcast.io.zarr_io import LevelReader, write_ome_zarr  # noqa: E402
from tagcast.model.labels import labels_from_array  # noqa: E402
from tagcast.model.volume import Volume  # noqa: E402
from tagcast.segmentation.editing import object_stats  # noqa: E402
from tagcast.viewer import level0_stats  # noqa: E402
from tagcast.viewer.editor import statistics  # noqa: E402
from tagcast.viewer.fine_levels import fine_levels  # noqa: E402

from tests.viewer.test_edit_region import SHAPE, _open  # noqa: E402
from tests.waiting import HANG_S  # noqa: E402

SPACING = (0.8, 0.8, 1.0)


def _arrays():
    """Three objects cut by the 16-voxel chunks' seams, on a noisy image (min/max, SD)."""
    x, y, z = np.meshgrid(*[np.arange(n) for n in SHAPE], indexing="ij")
    lab = np.zeros(SHAPE, np.uint8)
    lab[((x - 40) ** 2 + (y - 40) ** 2 + (z - 30) ** 2) < 14 ** 2] = 3
    lab[60:77, 10:33, 5:50] = 5                         # a box across several chunks
    lab[(x - 20) ** 2 + (y - 60) ** 2 < 5 ** 2] = 7     # a rod from face to face (z)
    rng = np.random.default_rng(0)
    data = (rng.normal(0, 40, SHAPE) + np.where(lab > 0, 300 * lab.astype(np.int32), 0)).astype(np.int16)
    return data, lab


@pytest.fixture
def zarr3(tmp_path):
    data, lab = _arrays()
    aff = np.diag([*SPACING, 1.0])
    write_ome_zarr(tmp_path / "ct.ome.zarr", Volume(data, SPACING, aff, path="ct.nii"),
                   labels_from_array(lab, affine=aff, spacing=SPACING), chunks=16, n_levels=3)
    return tmp_path / "ct.ome.zarr"


def _reference(folder):
    """object_stats of the file's level-0 arrays."""
    def whole(path):
        r = LevelReader(path, level=0)
        return r.read(tuple(slice(0, n) for n in r.shape))

    return object_stats(whole(folder / "labels" / "labels"), whole(folder), spacing=SPACING)


def _same(got, want):
    assert [r.value for r in got] == [r.value for r in want]
    for g, w in zip(got, want):
        assert (g.voxels, g.min, g.max) == (w.voxels, w.min, w.max), (g, w)
        assert g.volume_ml == pytest.approx(w.volume_ml, rel=1e-12)
        assert g.mean == pytest.approx(w.mean, rel=1e-9) and g.sd == pytest.approx(w.sd, rel=1e-9)
        assert g.surface_mm2 == pytest.approx(w.surface_mm2, rel=1e-9), g.value


def test_the_chunked_level_0_measurement_equals_object_stats_of_the_whole_file(zarr3):
    got = level0_stats.measure_level0(zarr3 / "labels" / "labels", zarr3, spacing=SPACING)
    _same(got, _reference(zarr3))


def test_the_table_shows_level_0_once_measured_and_says_so(zarr3, monkeypatch):
    gate = threading.Event()
    real = level0_stats.measure_level0

    def held(*a, **kw):               # the measurement waits until the test has seen the estimate
        gate.wait(60)
        return real(*a, **kw)

    monkeypatch.setattr(level0_stats, "measure_level0", held)
    st = _open(zarr3)
    level = fine_levels(st).level
    coarse = statistics.compute_stats(st)
    assert "measuring full resolution" in st.status, st.status
    assert statistics.level0_line(st).startswith(
        "measuring full resolution (level 0)... 0 %; until then the table is level "
        f"{level}'s, an estimate")
    with pytest.raises(TagcastError, match="being measured at full resolution"):
        statistics.export_csv(st, str(zarr3.parent / "early.csv"))     # no CSV of the estimate
    gate.set()
    o = statistics.lt.options(st, statistics.Tool.STATISTICS, statistics.StatsOptions)
    assert o.level0.wait(HANG_S)
    assert statistics.poll_level0(st)
    want = _reference(zarr3)
    _same(o.rows, want)
    assert [r.voxels for r in coarse] != [r.voxels for r in want]      # the level-2 table was off
    assert statistics.level0_line(st) == "measured on level 0 (the file's full resolution)"
    assert st.status.endswith("(measured on level 0, the file's full resolution)")
    out = statistics.export_csv(st, str(zarr3.parent / "full.csv"))
    lines = open(out).read().splitlines()
    assert [int(ln.split(",")[2]) for ln in lines[1:]] == [r.voxels for r in want]
    assert not math.isnan(float(lines[1].split(",")[3]))
