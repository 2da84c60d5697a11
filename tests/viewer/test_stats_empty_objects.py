"""The viewer's Stats table lists objects without voxels, as ``tagcast stats`` does (a row of 0
voxels, 0 mL, 0 mm², blank intensities) — it left them out, so the table and its CSV showed
fewer objects than the Segment list (and than ``tagcast stats`` of the saved file)."""

import csv
import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

from tagcast.viewer.editor import label_tools as lt
from tagcast.viewer.editor import logical, statistics
from tagcast.viewer.editor.state import Tool

from tests.viewer.test_edit_label_tools import tall_ui  # noqa: F401 (fixture)
from tests.viewer.test_editor import state  # noqa: F401 (fixture)


def test_an_emptied_object_is_a_zero_row_in_the_table_and_the_csv(state, tmp_path):
    logical.apply_logical(state, 3, "add", 7)             # 7's voxels move to 3: 7 is empty
    assert 7 in state.object_values()
    rows = statistics.compute_stats(state)
    assert [(r.value, r.voxels) for r in rows] == [(3, int((state.labels.original() == 3).sum())), (7, 0)]
    assert state.status.startswith("statistics of 2 objects")
    out = tmp_path / "stats.csv"
    statistics.export_csv(state, str(out))
    table = list(csv.DictReader(out.open()))
    assert table[1] == {"value": "7", "name": "lesion", "voxels": "0", "volume_ml": "0", "mean": "",
                        "sd": "", "min": "", "max": "", "surface_mm2": "0"}


def test_the_drawn_table_has_the_empty_objects_row(tall_ui):
    ui = tall_ui
    logical.apply_logical(ui.state, 3, "add", 7)
    ui.click_widget("edit:tool:statistics")
    ui.click_widget("edit:stats_compute")
    ui.frame()
    rows = lt.options(ui.state, Tool.STATISTICS, statistics.StatsOptions).rows
    assert [r.value for r in rows] == [3, 7]
    rects = ui.frame_ui.panel.rects
    assert all(f"edit:stats_cell:1:{i}" in rects for i in range(len(statistics.HEADERS)))
    cells = [statistics._cell(c, d) for c, d in zip(
        (rows[1].voxels, rows[1].volume_ml, rows[1].mean, rows[1].surface_mm2),
        (None, 1, 1, 0))]
    assert cells == ["0", "0.0", "", "0"]
