"""New object under a colour table that names more classes than the labels hold (``--lut
totalseg``): it took value 118 "object 118", and naming it "liver" put a second liver beside
liver = 5 without a word.  New object now offers the table's next free class whose name no
object carries, a named New object takes its own row, and a name another object already
carries is kept (values tell them apart, as in Slicer) but said in the status line."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.model.labels import labels_from_array
from tagcast.model.lut_files import preset_lut
from tagcast.viewer.actions import files, lut, scene
from tagcast.viewer.actions import undo as undo_actions
from tagcast.viewer.editor import objects

from tests.viewer.test_seeds_on_accepted_objects import state  # noqa: F401


def _names(st):
    return [st.entry(v).name for v in st.object_values()]


@pytest.fixture
def ct(state):  # noqa: F811
    """A scan with no labels yet and the whole totalseg table, as `tagcast view CT --lut
    totalseg` opens it."""
    scene.load_scene(state, state.volume, None, preset_lut("totalseg"))
    assert len(state.lut.entries) == 117 and state.labels is None
    return state


@pytest.fixture
def organs(state):  # noqa: F811
    """Spleen (1) and liver (5) painted, the panel's totalseg preset applied (rows for those)."""
    lab = np.zeros(state.volume.data.shape, np.uint8)
    lab[2:8, 2:8, 2:8] = 1
    lab[10:20, 10:20, 10:20] = 5
    scene.replace_labels(state, labels_from_array(lab, affine=state.volume.affine,
                                                  spacing=state.volume.spacing))
    files.apply_lut_preset(state, "totalseg")
    assert _names(state) == ["spleen", "liver"]
    return state


def test_new_object_takes_the_tables_next_free_class(ct):
    table = preset_lut("totalseg")
    v = objects.create_object(ct)                           # was 118 'object 118'
    assert v == 1 and ct.entry(1).name == table.entries[1].name == "spleen"
    assert ct.entry(1).rgba == table.entries[1].rgba        # the class's own colour
    assert ct.object_values() == [1] and ct.editor.value == 1 and ct.editor.seed_value == 1
    assert ct.status == "created object 1: spleen"
    assert objects.create_object(ct) == 2 and ct.entry(2).name == "kidney_right"
    assert len(set(_names(ct))) == 2
    undo_actions.undo(ct)
    undo_actions.undo(ct)
    assert ct.object_values() == []
    assert ct.entry(1).name == "spleen"                     # the table's row stays


def test_a_named_new_object_takes_its_classes_value(ct):
    v = objects.create_object(ct, "Liver")                  # the table's 5, any case
    assert v == 5 and ct.entry(5).name == "liver"           # the class keeps its spelling
    assert ct.entry(5).rgba == preset_lut("totalseg").entries[5].rgba
    assert ct.status == "created object 5: liver"
    assert objects.create_object(ct) == 1                   # spleen is still free


def test_naming_an_object_after_a_table_row_says_which_value_has_it(ct):
    v = objects.create_object(ct, "cyst")                   # no such class: above the table
    assert v == 118 and ct.entry(v).name == "cyst"
    lut.rename(ct, v, "liver", merge=False)                 # the table's 5, no object
    assert ct.status.startswith("'liver' is value 5's name in the colour table")


def test_a_second_liver_is_kept_but_said(organs):
    v = objects.create_object(organs, "liver")              # liver = 5 is an object already
    # a fresh value above the whole table (6 would be TotalSegmentator's stomach)
    assert v == 118 and organs.entry(v).name == "liver"
    assert "object 5 is also named 'liver'" in organs.status
    w = objects.create_object(organs)
    lut.rename(organs, w, "liver", merge=False)
    assert "object 5 is also named 'liver'" in organs.status
    lut.rename(organs, w, "liver 2", merge=False)
    assert organs.status == f"{w}: named 'liver 2'"


def test_without_a_table_of_free_classes_new_object_is_above_the_largest(state):  # noqa: F811
    first = objects.create_object(state)
    second = objects.create_object(state)
    assert second == first + 1 and state.entry(second).name == f"object {second}"
