"""Keys typed while a modal is up do nothing behind it (WALK, session 3): under Xvfb the
'Restore autosave' prompt was open and typing "kidney cyst" (meant for a field) turned the 3D
view to inferior ('i'), chose the erase tool ('e') and navigate ('n') behind the prompt."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL


def test_view_and_tool_keys_wait_while_the_error_popup_is_up(make_ui):
    ui = make_ui((1100, 720))
    st = ui.state
    st.error = "something went wrong"
    ui.frame()
    ui.frame()
    camera = (st.camera.azimuth, st.camera.elevation)
    tool = st.editor.tool if st.editor is not None else None
    for key in ("i", "e", "tab", "_3"):
        ui.key(key)
    assert (st.camera.azimuth, st.camera.elevation) == camera and st.panel_visible
    assert (st.editor.tool if st.editor is not None else None) == tool
    ui.click_widget("error_ok")
    ui.frame()
    ui.key("i")                                     # the popup gone: the key acts again
    assert (st.camera.azimuth, st.camera.elevation) != camera
