"""New object while a grow preview is on show: it was created in the preview's labels, and a
Discard then dropped it (its name and row gone) while the brush and the seed brush still pointed
at its value — the next Grow made it "label 2".  New object now waits for Accept or Discard, as
the other object edits do (greyed out; the call says why)."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import pytest
from tagcast.errors import TagcastError
from tagcast.viewer.editor import grow_preview, objects

from tests.viewer.test_edit_walkthrough import _preview
from tests.viewer.test_editor import ui  # noqa: F401


def test_new_object_waits_for_accept_or_discard_of_the_preview(ui):  # noqa: F811
    st = ui.state
    _preview(ui)
    values = list(st.object_values())
    ui.click_widget("edit:new")
    ui.frame()
    assert st.object_values() == values and st.error is None
    with pytest.raises(TagcastError, match="accept or discard the grow preview"):
        objects.create_object(st, "spleen")
    ui.click_widget("edit:discard")
    ui.frame()
    assert not grow_preview.active(st)
    ui.click_widget("edit:new")                       # after the Discard it works
    assert len(st.object_values()) == len(values) + 1
