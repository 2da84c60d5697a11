"""Ctrl+Q closes the window, asking first when edits are not saved (WALK, session 3): the user
guide and the close prompt's docstring said "its close button, Esc or Ctrl+Q", but no key did
it — under Xvfb, Ctrl+Q and Esc left the viewer open with no word.  (Esc stays the key that
closes popups: it does not quit.)"""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

from tagcast.viewer.editor import objects

from tests.viewer.test_nothing_lost import _paint, ui  # noqa: F401


def test_ctrl_q_with_unsaved_edits_asks_and_without_closes(ui):  # noqa: F811
    st = ui.state
    objects.create_object(st, "new")
    _paint(st, value=8)
    ui.key("q", ctrl=True)
    assert st.quit_requested or ui.nothing_lost.asking
    assert ui.step()                               # not closed: the prompt is up
    ui.frame()
    assert ui.nothing_lost.asking and "unsaved:save" in ui.frame_ui.panel.rects
    ui.click_widget("unsaved:discard")
    ui.frame()
    assert not ui.step()                           # Discard: it closes


def test_q_alone_and_escape_do_not_quit(ui):  # noqa: F811
    ui.key("q")
    ui.key("escape")
    assert not ui.state.quit_requested and ui.step()
