"""``benchmarks.cpu_settle.settle``: waits out another thread's leftover CPU before a timing
(fake clocks: counts the windows slept, never a duration)."""

from __future__ import annotations

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from benchmarks.cpu_settle import settle  # noqa: E402


class _Process:
    """A process clock that a spinning thread advances by ``busy[k]`` CPU seconds in the
    k-th sleep (a BLAS worker waiting for work, then asleep)."""

    def __init__(self, busy):
        self.busy, self.now, self.sleeps = list(busy), 0.0, 0

    def clock(self):
        return self.now

    def sleep(self, step):
        self.now += self.busy[self.sleeps] if self.sleeps < len(self.busy) else 0.0
        self.sleeps += 1


def test_returns_after_the_first_quiet_window():
    p = _Process([0.0])
    assert settle(clock=p.clock, sleep=p.sleep) == 1 and p.sleeps == 1


def test_waits_while_another_thread_spins():
    p = _Process([0.02, 0.02, 0.015, 0.0005])   # spins three windows, then sleeps
    assert settle(clock=p.clock, sleep=p.sleep) == 4 and p.sleeps == 4


def test_gives_up_after_max_steps():
    p = _Process([0.02] * 50)
    assert settle(clock=p.clock, sleep=p.sleep, max_steps=7) == 7 and p.sleeps == 7


def test_real_clocks_settle_in_an_idle_process():
    assert 1 <= settle() <= 100
