"""Lookup-table edits (undoable): colour, opacity, name, visibility, mode, ramp, solo, focus of the
filtered rows. (A section of the panel's actions: :mod:`tagcast.viewer.actions`.)"""

from __future__ import annotations

from dataclasses import replace

from tagcast.errors import TagcastError
from tagcast.model.lut import OBJECT_MODES
from tagcast.model.state import Edit, ViewerState, label_value
from tagcast.viewer.actions.checks import finite, floats


def apply_entries(state: ViewerState, entries: dict) -> None:
    state.lut.apply_entries(entries)


def _edit(state: ViewerState, description: str, new_entries: dict, merge_key=None) -> None:
    """Apply ``{value: LutEntry}`` and record the step for undo."""
    before = {v: (replace(state.lut.entries[v]) if v in state.lut.entries else None) for v in new_entries}
    if all(before[v] == new_entries[v] for v in new_entries):
        return  # no-op edits (a widget reporting the same value) leave no undo step
    apply_entries(state, new_entries)
    state.history.push(Edit("lut", description, before,
                            {v: replace(e) for v, e in new_entries.items()}, merge_key))


def set_colour(state: ViewerState, value: int, rgba, *, merge: bool = True) -> None:
    """Set an object's RGBA (3 or 4 floats in [0, 1])."""
    e = state.entry(value)
    rgba = floats("colour", rgba)
    if len(rgba) == 3:
        rgba = rgba + (e.rgba[3],)
    _edit(state, f"colour of {value}", {e.value: replace(e, rgba=rgba)},
          ("rgba", e.value) if merge else None)


def set_opacity(state: ViewerState, value: int, alpha: float, *, merge: bool = True) -> None:
    """Set an object's opacity (alpha in [0, 1])."""
    e = state.entry(value)
    _edit(state, f"opacity of {value}", {e.value: replace(e, rgba=e.rgba[:3] + (finite("opacity", alpha),))},
          ("rgba", e.value) if merge else None)


def rename(state: ViewerState, value: int, name: str, *, merge: bool = True) -> None:
    """Rename an object.  A name another value carries is kept (values tell objects apart, as
    in Slicer) and the status says so: two objects never share a name silently."""
    from tagcast.viewer.editor.objects import name_clash

    e = state.entry(value)
    _edit(state, f"name of {value}", {e.value: replace(e, name=str(name))},
          ("name", e.value) if merge else None)
    # the status always says the outcome, so a clash said for one keystroke does not linger
    state.status = name_clash(state, e.value, str(name)) or f"{e.value}: named '{name}'"


def set_visible(state: ViewerState, value: int, visible: bool) -> None:
    """Show or hide one object (hidden objects are anonymous to the renderer)."""
    e = state.entry(value)
    _edit(state, f"{'show' if visible else 'hide'} {value}", {e.value: replace(e, visible=bool(visible))})


def set_mode(state: ViewerState, value: int, mode: str) -> None:
    """Per-object render mode: dvr, mip, iso or contour."""
    if mode not in OBJECT_MODES:
        raise TagcastError(f"unknown object mode {mode!r}; use one of {', '.join(OBJECT_MODES)}")
    e = state.entry(value)
    _edit(state, f"mode of {value}", {e.value: replace(e, mode=mode)})


def set_ramp(state: ViewerState, value: int, ramp) -> None:
    """Per-object intensity ramp ``(low, high)`` or None (flat colour)."""
    e = state.entry(value)
    if ramp is not None:
        ramp = floats("ramp", ramp)
        if len(ramp) != 2:
            raise TagcastError(f"ramp of {value}: expected (low, high), got {ramp!r}")
    _edit(state, f"ramp of {value}", {e.value: replace(e, ramp=ramp)})


def _set_visibility(state: ViewerState, description: str, visible_of) -> None:
    values = state.object_values()
    new = {}
    for v in values:
        e = state.entry(v)
        want = bool(visible_of(v, e))
        if want != e.visible:
            new[v] = replace(e, visible=want)
    if new:
        _edit(state, description, new)


def solo(state: ViewerState, value: int) -> None:
    """Show only this object (all the others hidden); solo again on the sole object shows what
    was shown before the solo (objects hidden then stay hidden), or all when that is unknown."""
    value = label_value(value)
    values = state.object_values()
    only = all(state.entry(v).visible == (v == int(value)) for v in values)
    if not only:
        _set_visibility(state, f"solo {value}", lambda v, e: v == int(value))
        return
    shown_before = _shown_before_solo(state, int(value))
    if shown_before is None:
        _set_visibility(state, "show all", lambda v, e: True)
    else:
        _set_visibility(state, f"un-solo {value}", lambda v, e: shown_before.get(v, e.visible))


def _shown_before_solo(state: ViewerState, value: int) -> dict | None:
    """``{value: visible}`` of the objects the solo of ``value`` hid, when that solo is the last
    step that changed any object's visibility (else None)."""
    for edit in reversed(state.history.undo_stack):
        if edit.kind != "lut":
            continue
        changed = any(before is None or after is None or before.visible != after.visible
                      for before, after in ((edit.before.get(v), edit.after.get(v))
                                            for v in edit.after))
        if not changed:
            continue                       # a colour or name edit since the solo
        if edit.description != f"solo {value}":
            return None
        return {v: e.visible for v, e in edit.before.items() if e is not None}
    return None


def filtered_values(state: ViewerState) -> list[int]:
    """The table rows that pass the name filter (case-insensitive substring, or the label number)."""
    text = state.filter_text.strip().lower()
    values = state.object_values()
    if not text:
        return values
    return [v for v in values if text in state.entry(v).name.lower() or text == str(v)]


def focus_all(state: ViewerState) -> None:
    """Show every object that passes the filter."""
    rows = set(filtered_values(state))
    _set_visibility(state, "show all", lambda v, e: True if v in rows else e.visible)


def focus_none(state: ViewerState) -> None:
    """Hide every object that passes the filter."""
    rows = set(filtered_values(state))
    _set_visibility(state, "hide all", lambda v, e: False if v in rows else e.visible)


def focus_invert(state: ViewerState) -> None:
    """Invert visibility of the objects that pass the filter."""
    rows = set(filtered_values(state))
    _set_visibility(state, "invert", lambda v, e: (not e.visible) if v in rows else e.visible)


def focus_only_filtered(state: ViewerState) -> None:
    """Show exactly the objects that pass the filter, hide all others (one undo step: "find
    kidney, show just those" in one click)."""
    rows = set(filtered_values(state))
    _set_visibility(state, "show only the filtered rows", lambda v, e: v in rows)


def set_filter(state: ViewerState, text: str) -> None:
    state.filter_text = str(text)


def seal(state: ViewerState) -> None:
    """A continuous edit (slider, colour drag, typing) ended: the next edit is a new undo step."""
    state.history.seal()
