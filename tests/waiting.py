"""How long a test waits for background work (a reader thread, a job, a child process).

:data:`HANG_S` is a hang guard, not a performance bound: a test waits for the work's own
completion signal (a flag, an event, a file) and gives up only when the work is clearly stuck,
so a slow, loaded machine never fails a test.  How fast the work is belongs in benchmarks/."""

HANG_S = 600.0


def without_progress(stderr: str) -> str:
    """``stderr`` of a CLI run without the reading-progress lines (``tagcast: reading NAME
    42 %``, ``tagcast: building level 1 of NAME 100 %``): :class:`tagcast.progress.StderrProgress`
    prints them only for work that took over a second, so whether they appear depends on the
    machine's load — a test that wants "nothing else was said" compares what remains."""
    import re

    line = re.compile(r"^tagcast: [a-z][a-z0-9 ]* \S+ +\d+ %$")
    kept = [part for raw in stderr.splitlines(keepends=True)
            for part in [raw.split("\r")[-1]] if not line.match(part.strip())]
    return "".join(kept)
