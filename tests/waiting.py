"""How long a test waits for background work (a reader thread, a job, a child process).

:data:`HANG_S` is a hang guard, not a performance bound: a test waits for the work's own
completion signal (a flag, an event, a file) and gives up only when the work is clearly stuck,
so a slow, loaded machine never fails a test.  How fast the work is belongs in benchmarks/."""

HANG_S = 600.0
