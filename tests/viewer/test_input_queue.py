"""The viewer's input queue on its own (no GL): what one frame delivers to ImGui and what waits,
and the key presses the viewer's shortcuts get."""

from imgui_bundle import imgui

from tagcast.viewer.input_queue import InputQueue

K = imgui.Key


class FakeIO:
    """Records what the queue hands to ImGui."""

    def __init__(self):
        self.got = []
        self.config_input_trickle_event_queue = True

    def add_key_event(self, key, down):
        self.got.append(("key", key, down))

    def add_input_character(self, c):
        self.got.append(("char", chr(c)))

    def add_mouse_pos_event(self, x, y):
        self.got.append(("pos", x, y))

    def add_mouse_button_event(self, b, down):
        self.got.append(("button", b, down))

    def add_mouse_wheel_event(self, dx, dy):
        self.got.append(("wheel", dy))


def _frames(q, n=10):
    out = []
    for _ in range(n):
        io = FakeIO()
        q.deliver(io)
        assert io.config_input_trickle_event_queue is False
        out.append(io.got)
        if not q.events:
            break
    return out


def _type(q, text):
    for ch in text:
        key = getattr(K, ch)
        q.key(key, True)
        q.char(ord(ch))
        q.key(key, False)


def test_typed_text_arrives_in_one_frame_and_the_key_ups_in_the_next():
    q = InputQueue(imgui)
    _type(q, "abc")
    first, second = _frames(q)
    assert [e[1] for e in first if e[0] == "char"] == ["a", "b", "c"]
    assert [e for e in second] == [("key", K.a, False), ("key", K.b, False), ("key", K.c, False)]


def test_a_modifier_released_in_its_keys_frame_waits():
    q = InputQueue(imgui)
    q.key(K.left_ctrl, True)
    _frames(q)
    q.key(K.a, True)
    q.key(K.left_ctrl, False)
    q.key(K.a, False)
    q.char(ord("x"))
    first, second = _frames(q)
    assert first == [("key", K.a, True)]               # Ctrl still held for this frame's A
    assert second[:2] == [("key", K.left_ctrl, False), ("key", K.a, False)]
    assert ("char", "x") in second


def test_a_click_takes_two_frames_and_a_later_move_waits_for_the_release():
    q = InputQueue(imgui)
    q.mouse_button(0, True)
    q.mouse_button(0, False)
    q.mouse_pos(50, 50)
    first, second = _frames(q)
    assert first == [("button", 0, True)]
    assert second == [("button", 0, False), ("pos", 50, 50)]


def test_a_press_after_a_move_in_the_same_frame_waits_a_frame():
    """The pointer arrives in one frame, the press in the next (a tab counts as hovered from the
    frame after the pointer arrived)."""
    q = InputQueue(imgui)
    q.mouse_pos(10, 10)
    q.mouse_button(0, True)
    q.mouse_button(0, False)
    q.mouse_pos(50, 50)
    assert _frames(q) == [[("pos", 10, 10)], [("button", 0, True)],
                          [("button", 0, False), ("pos", 50, 50)]]


def test_every_press_is_recorded_in_order_with_its_modifiers():
    q = InputQueue(imgui)
    for key in (K._1, K._2, K._1):
        q.key(key, True)
        q.key(key, False)
    q.key(K.left_ctrl, True)
    q.key(K.z, True)
    q.key(K.left_ctrl, False)
    q.key(K.z, False)
    presses = q.take_presses()
    assert [(p.key, p.ctrl) for p in presses] == [(K._1, False), (K._2, False), (K._1, False),
                                                  (K.z, True)]
    assert q.take_presses() == []


def test_a_held_back_enter_keeps_the_text_after_it_behind_it():
    q = InputQueue(imgui)
    q.key(K.enter, True)
    q.key(K.enter, False)
    q.key(K.enter, True)                               # a second Enter in the same frame
    q.char(ord("q"))
    assert _frames(q) == [[("key", K.enter, True)], [("key", K.enter, False)],
                          [("key", K.enter, True), ("char", "q")]]   # q stays after the Enter
