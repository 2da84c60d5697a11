"""The viewer's keyboard shortcuts. (A section of the panel's actions:
:mod:`tagcast.viewer.actions`.)"""

from __future__ import annotations

from tagcast.model.state import ViewerState
from tagcast.viewer.actions.camera import centre_on, reset_view, set_view
from tagcast.viewer.actions.undo import redo, undo

KEY_VIEWS = {"1": "anterior", "2": "posterior", "3": "left", "4": "right", "5": "superior",
             "6": "inferior", "a": "anterior", "p": "posterior", "l": "left", "r": "right",
             "s": "superior", "i": "inferior"}


def key(state: ViewerState, name: str, *, ctrl: bool = False, shift: bool = False) -> bool:
    """Keyboard shortcut by key name ('1'…'6', 'a', 'p', 'l', 'r', 's', 'i', 'home', 'f12',
    'tab', 'z', 'y', 'q' with Ctrl: quit, 's' with Ctrl: save the scene, 'escape'); returns True when the key did something."""
    name = name.lower()
    if ctrl and name == "z":
        return redo(state) if shift else undo(state)
    if ctrl and name == "y":
        return redo(state)
    if ctrl and name == "s":     # save the scene again (File tab, Save scene names it first)
        from tagcast.viewer.actions.scene_file import quick_save

        quick_save(state)
        return True
    if ctrl and name == "q":     # close the window (the host asks first with unsaved edits)
        state.quit_requested = True
        return True
    if ctrl:
        return False
    if name in KEY_VIEWS:
        set_view(state, KEY_VIEWS[name])
        return True
    if name in ("home", "0"):
        reset_view(state)
        return True
    if name in ("f12", "f2"):
        state.screenshot_requests.append(None)
        return True
    if name in ("tab", "h"):
        state.panel_visible = not state.panel_visible
        return True
    present = sorted(state.selection & set(state.object_values())) if state.labels is not None else []
    if name == "c" and present:
        centre_on(state, present[0])
        return True
    return False
