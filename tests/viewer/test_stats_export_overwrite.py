"""The Stats tool's Export CSV over an existing file: it said "use --force to overwrite it" (a
CLI option; the viewer has none), kept "saved the statistics …" in the status row after the
refusal, and there was no overwrite switch next to Export CSV to tick."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

from tagcast.viewer.editor import statistics

from tests.viewer.test_edit_label_tools import tall_ui  # noqa: F401


def test_export_over_a_file_names_the_switch_beside_it_and_ticking_it_replaces(tall_ui, tmp_path):  # noqa: F811
    ui = tall_ui
    st = ui.state
    out = tmp_path / "stats.csv"
    out.write_text("old\n")
    ui.click_widget("edit:tool:statistics")
    statistics.set_stats_path(st, str(out))
    ui.click_widget("edit:stats_compute")
    st.status = "saved the statistics of 2 objects to an earlier file"
    ui.click_widget("edit:stats_export")
    assert st.error and "--force" not in st.error and "tick 'overwrite'" in st.error, st.error
    assert not st.status.startswith("saved"), st.status
    assert out.read_text() == "old\n"
    ui.click_widget("error_ok")
    ui.click_widget("overwrite:stats")          # the switch beside Export CSV
    ui.click_widget("edit:stats_export")
    assert st.error is None and st.status.startswith("saved the statistics")
    assert out.read_text().startswith("value,name,voxels")
