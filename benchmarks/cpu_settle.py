"""Wait until this process's other threads are idle before a CPU time is taken.

``time.process_time()`` counts every thread of the process.  After the random walker (scipy /
pyamg on OpenBLAS) its BLAS worker threads keep spinning for a while, waiting for more work,
and that CPU was charged to whatever the benchmark timed next — in ``interactive_bench`` the
default, which runs first on every case, right after the previous case's random walker: on the
breast1 lesion its cold first grow read 22.6 ms of process time against 10.7 ms of its own
thread's (docs/grow.md, "Fixed costs, fourth pass").  :func:`settle` sleeps in short steps until
one step passes with (almost) no CPU used by the process, so the next timing counts only what
the timed code itself runs, its own threads included.  It changes no result.
"""

from __future__ import annotations

import time

STEP_S = 0.02      # one quiet window
QUIET_S = 0.001    # CPU the whole process may use in a window and still count as idle
MAX_STEPS = 100    # give up after this many windows (2 s): a peer that never stops spinning


def settle(*, step=STEP_S, quiet=QUIET_S, max_steps=MAX_STEPS, clock=time.process_time,
           sleep=time.sleep):
    """Sleep ``step`` seconds at a time until a window in which the process used at most
    ``quiet`` CPU seconds (``clock``: the process's CPU clock); returns the windows slept."""
    for n in range(1, max_steps + 1):
        c0 = clock()
        sleep(step)
        if clock() - c0 <= quiet:
            return n
    return max_steps
