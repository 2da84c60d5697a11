"""Every label tool's button does its work when clicked in the Edit tab (not only when its
action is called): a button whose ImGui ID collides with another widget's — the Hollow tool's
radio button and its Hollow button were both "Hollow" — is drawn but never fires."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.viewer.editor import logical, smoothing
from tagcast.viewer.editor import state as es

from tests.viewer.test_edit_label_tools import tall_ui  # noqa: F401
from tests.viewer.test_editor import _file

BUTTONS = [("hollow", "edit:hollow"), ("margin", "edit:margin_grow"),
           ("margin", "edit:margin_shrink"), ("smoothing", "edit:smooth"),
           ("logical", "edit:logical")]


@pytest.mark.parametrize("tool, button", BUTTONS)
def test_a_click_on_the_tools_button_changes_the_object_in_one_undo_step(tall_ui, tool, button):  # noqa: F811
    ui = tall_ui
    st = ui.state
    es.set_value(st, 3)                                  # the liver box
    logical.set_logical(st, op="add", modifier=7)        # the lesion ball inside it
    smoothing.set_smoothing(st, method="opening", mm=8.0)  # rounds the box's corners off
    ui.click_widget(f"edit:tool:{tool}")
    before = _file(st).copy()
    n = len(st.history.undo_stack)
    ui.click_widget(button)
    ui.frame()
    assert st.error is None, st.error
    assert len(st.history.undo_stack) == n + 1, st.status     # the click did the work
    assert (_file(st) != before).any()
    ui.key("z", ctrl=True)
    ui.frame()
    assert np.array_equal(_file(st), before)
