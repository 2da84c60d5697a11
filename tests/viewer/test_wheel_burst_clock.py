"""A wheel burst over the 3D view renders at drag quality until the wheel has rested
``idle_refine_s`` on the frame's injected clock (``ViewerFrame.clock``), then refines once.  The
timer read ``time.monotonic`` directly, so no test could step it: here the clock is a fake one,
and frames and raymarches are counted — no durations."""

from __future__ import annotations

import pytest


class FakeClock:
    def __init__(self):
        self.t = 500.0

    def __call__(self) -> float:
        return self.t


@pytest.fixture
def ui(make_ui):
    ui = make_ui((480, 320))
    ui.frame_ui.clock = FakeClock()
    ui.frame_ui.idle_refine_s = 100.0       # far beyond any real frame time: only the fake
    rect = ui.frame_ui.view3d_rect          # clock's step can end the burst
    ui.mouse(rect.x + rect.w / 2, rect.y + rect.h / 2)
    ui.frame()
    return ui


def test_the_burst_ends_when_the_injected_clock_passes_the_rest_time(ui):
    fu, st = ui.frame_ui, ui.state
    ui.wheel(1)
    ui.frame()
    assert st.interacting                       # drag quality while the wheel turns
    for _ in range(5):                          # the clock stands still: still the burst
        ui.frame()
        assert st.interacting
    fu.clock.t += 99.0
    ui.frame()
    assert st.interacting                       # 99 of the 100 s: not yet
    renders = fu.renders
    fu.clock.t += 1.0
    ui.frame()
    assert not st.interacting                   # rested 100 s on the injected clock: refined
    assert fu.renders == renders + 1            # one raymarch at full quality
    ui.frame()
    assert fu.renders == renders + 1            # and then no more


def test_a_notch_within_the_rest_time_keeps_the_burst_going(ui):
    fu, st = ui.frame_ui, ui.state
    ui.wheel(1)
    ui.frame()
    fu.clock.t += 60.0
    ui.wheel(1)                                 # the second notch restarts the rest time
    ui.frame()
    fu.clock.t += 60.0                          # 120 s after the first, 60 after the second
    ui.frame()
    assert st.interacting
    fu.clock.t += 40.0
    ui.frame()
    assert not st.interacting
