"""Paint chosen with no object picks the first object for the brush (as Slicer's selected
segment); the seeds' target follows it, as the guide says ("seeds for … follows object until you
choose something else").  CT walk (docs/walk-ct-tools.md): after reopening a saved scene, Paint
took the liver but 'seeds for' stayed empty, and the next seed stroke was refused."""

from tagcast.viewer.editor import tools
from tagcast.viewer.editor import state as es

from tests.viewer.test_editor import state  # noqa: F401


def test_paint_with_no_object_takes_the_first_and_the_seeds_follow(state):  # noqa: F811
    ed = es.editor(state)
    assert ed.value is None and ed.seed_value is None
    tools.set_tool(state, "paint")
    first = state.object_values()[0]
    assert ed.value == first and ed.seed_value == first


def test_a_chosen_seed_target_is_kept(state):  # noqa: F811
    ed = es.editor(state)
    ed.seed_value = es.BACKGROUND_SEED
    tools.set_tool(state, "paint")
    assert ed.value == state.object_values()[0] and ed.seed_value == es.BACKGROUND_SEED
