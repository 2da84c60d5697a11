"""The viewer's status lines count in English at 1 too (tagcast.wording.count, as the
commands): "statistics of 1 object", "saved the statistics of 1 object", "(1 voxel)" — they
said "1 objects", "1 voxels"."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

from tagcast.viewer.editor import islands, objects, statistics
from tagcast.viewer.editor.state import editor

from tests.viewer.test_editor import state  # noqa: F401


def test_statistics_of_one_object(state, tmp_path):  # noqa: F811
    objects.delete_object(state, 7)                    # the synthetic scene: 3 liver, 7 lesion
    statistics.compute_stats(state)
    assert state.status == "statistics of 1 object"
    statistics.export_csv(state, str(tmp_path / "s.csv"))
    assert state.status.startswith("saved the statistics of 1 object to ")


def test_an_islands_click_on_a_one_voxel_piece(state):  # noqa: F811
    lab = state.labels
    lab.ids[45, 45, 45] = lab.compact_of(3)            # a lone liver voxel far from the rest
    state.labels_changed(None)
    editor(state).island_click = "remove"
    assert islands.island_click(state, (45, 45, 45), background=False)
    name = state.entry(3).name
    assert state.status == f"{name}: removed the piece at voxel (46, 46, 46) (1 voxel)"
