"""The viewer's input events, handed to ImGui frame by frame — all of a frame's events at once,
without losing a quick tap.

ImGui's own queue "trickles": once a key (or button) changed in a frame, it stops and keeps
*every* later event for the next frame.  Typing ``abc`` is ``a↓ 'a' a↑ b↓ 'b' b↑ …``, so one
character arrived per frame (36 characters took 36 frames, 2.5 s on llvmpipe), and 27 quick view
keys took 54 frames (6 s).  Without trickling, though, a press and release in one frame would be
lost, and a modifier released in the frame of its key (``ctrl↓ | a↓ ctrl↑``: a rolled quick tap)
turned Ctrl+A into a plain A.

:class:`InputQueue` replaces ImGui's trickling (``io.config_input_trickle_event_queue`` off) with
one that defers only what must wait:

* a key's (or mouse button's) second change in a frame waits for the next frame — just that key,
  so the characters typed after it still arrive in this frame;
* a modifier change after a key or button event in the same frame waits (the key saw the
  modifiers as they were), and so does everything after it;
* a deferred press of a non-character key (Enter, Backspace, arrows …) or of a mouse button
  holds back everything after it, so order-sensitive input keeps its order;
* a mouse button pressed after the pointer moved in the same frame waits for the next frame:
  ImGui's tabs and the Objects table's rows (items that allow overlap) count as hovered only
  from the frame after the pointer arrived, so a tap at a new place (a touch screen, xdotool's
  ``mousemove X Y click 1``) pressed a tab that was not hovered yet and the tab did not open.

The viewer's own shortcuts do not wait at all: :attr:`InputQueue.presses` records every key
press when it is pushed, with the modifiers held then, and the frame handles all of them
(:meth:`InputQueue.take_presses`) — 27 view keys in one frame.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class KeyPress:
    """A key pressed: its ImGui key and the modifiers held at that moment."""

    key: object
    ctrl: bool = False
    shift: bool = False


class InputQueue:
    """Mouse, key and character events of a window (or the headless UI), delivered to ImGui's
    io by :meth:`deliver` once per frame, before ``imgui.new_frame()``."""

    def __init__(self, imgui):
        self.imgui = imgui
        k = imgui.Key
        self._ctrl_keys = {k.left_ctrl, k.right_ctrl, k.mod_ctrl}
        self._shift_keys = {k.left_shift, k.right_shift, k.mod_shift}
        self._modifiers = self._ctrl_keys | self._shift_keys | {
            k.left_alt, k.right_alt, k.mod_alt, k.left_super, k.right_super, k.mod_super}
        names = [chr(c) for c in range(ord("a"), ord("z") + 1)] + [f"_{d}" for d in range(10)] + [
            "space", "apostrophe", "comma", "minus", "period", "slash", "semicolon", "equal",
            "left_bracket", "backslash", "right_bracket", "grave_accent"] + [
            f"keypad{d}" for d in range(10)]
        self._char_keys = {getattr(k, n) for n in names if hasattr(k, n)}
        self.events: list[tuple] = []
        self.presses: list[KeyPress] = []
        self._held = {"ctrl": set(), "shift": set()}
        self._pos = None       # the pointer's last position handed to ImGui
        self.path: list[tuple[float, float]] = []   # every position delivered, in order

    # ---- pushing (what the window's callbacks and the headless UI call) ------------------------
    def key(self, key, down: bool) -> None:
        self.events.append(("key", key, bool(down)))
        for name, keys in (("ctrl", self._ctrl_keys), ("shift", self._shift_keys)):
            if key in keys:
                (self._held[name].add if down else self._held[name].discard)(key)
        if down and key not in self._modifiers:
            self.presses.append(KeyPress(key, bool(self._held["ctrl"]), bool(self._held["shift"])))

    def char(self, code: int) -> None:
        self.events.append(("char", int(code)))

    def mouse_pos(self, x: float, y: float) -> None:
        self.events.append(("pos", float(x), float(y)))

    def mouse_button(self, button: int, down: bool) -> None:
        self.events.append(("button", int(button), bool(down)))

    def wheel(self, dx: float, dy: float) -> None:
        self.events.append(("wheel", float(dx), float(dy)))

    # ---- one frame ---------------------------------------------------------------------------
    def take_presses(self) -> list[KeyPress]:
        """Every key pressed since the last call, in order (the viewer's shortcuts)."""
        presses, self.presses = self.presses, []
        return presses

    def take_path(self) -> list[tuple[float, float]]:
        """Every pointer position delivered since the last call, in order: ImGui keeps only the
        last of a frame, and a freehand outline (Scissors) drawn faster than the frames needs
        the places in between."""
        path, self.path = self.path, []
        return path

    def deliver(self, io) -> int:
        """Hand this frame's events to ImGui's ``io`` (see the module docstring for what waits);
        returns how many were delivered."""
        io.config_input_trickle_event_queue = False
        changed: set = set()      # keys / ("button", b) changed this frame
        waiting: set = set()      # keys / buttons with an event kept for the next frame
        key_or_button_seen = blocked = moved = False
        kept, delivered = [], 0
        for event in self.events:
            kind = event[0]
            if blocked:
                kept.append(event)
                continue
            if kind in ("key", "button"):
                ident = event[1] if kind == "key" else ("button", event[1])
                modifier = kind == "key" and event[1] in self._modifiers
                tap_after_move = kind == "button" and event[2] and moved
                if (ident in changed or ident in waiting or (modifier and key_or_button_seen)
                        or tap_after_move):
                    kept.append(event)
                    waiting.add(ident)
                    # what came after a held-back modifier, button or non-character key press
                    # happened in another state: it waits too
                    down = event[2]
                    blocked = (modifier or kind == "button"
                               or (down and event[1] not in self._char_keys))
                    continue
                changed.add(ident)
                if not modifier:
                    key_or_button_seen = True
                self._send(io, event)
            else:
                if kind == "pos":     # (the same place again, as a press's own event, is no move)
                    moved = moved or event[1:] != self._pos
                    self._pos = event[1:]
                    self.path.append(event[1:])
                self._send(io, event)
            delivered += 1
        self.events = kept
        return delivered

    def _send(self, io, event) -> None:
        kind = event[0]
        if kind == "key":
            io.add_key_event(event[1], event[2])
        elif kind == "char":
            io.add_input_character(event[1])
        elif kind == "pos":
            io.add_mouse_pos_event(event[1], event[2])
        elif kind == "button":
            io.add_mouse_button_event(event[1], event[2])
        else:
            io.add_mouse_wheel_event(event[1], event[2])
