"""Logical subtract / intersect with another object as the modifier: one label map holds one
value per voxel, so two objects never share a voxel — subtract changes nothing and intersect
empties the object, every time.  The CT walk (docs/walk-ct-tools.md): 'subtract bone with
stomach: nothing changed', then 'intersect' deleted the whole bone object (2002 voxels) without a
word.  Both are greyed out in the Edit tab with the reason and what to use instead."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.viewer.editor import logical, tools
from tagcast.viewer.editor import state as es

from tests.viewer.test_edit_label_tools import tall_ui  # noqa: F401


@pytest.mark.parametrize("op, says", [("subtract", "changes nothing"),
                                      ("intersect", "empty")])
def test_subtract_and_intersect_of_two_objects_are_greyed_out_saying_why(tall_ui, op, says):  # noqa: F811
    ui = tall_ui
    panel = ui.frame_ui.panel
    tools.set_tool(ui.state, "logical")
    es.set_value(ui.state, 3)
    logical.set_logical(ui.state, op=op, modifier=7)
    before = ui.state.labels.original().copy()
    ui.frame()
    why = panel.disabled["edit:logical"]
    assert why and "never share" in why and says in why
    x0, y0, x1, y1 = panel.rects["edit:logical"]
    ui.click((x0 + x1) / 2, (y0 + y1) / 2)             # a press does nothing
    ui.frame()
    assert np.array_equal(ui.state.labels.original(), before)


@pytest.mark.parametrize("op", ["add", "copy", "invert"])
def test_the_other_operations_stay_available(tall_ui, op):  # noqa: F811
    ui = tall_ui
    tools.set_tool(ui.state, "logical")
    es.set_value(ui.state, 3)
    logical.set_logical(ui.state, op=op, modifier=7)
    ui.frame()
    assert ui.frame_ui.panel.disabled["edit:logical"] is None
