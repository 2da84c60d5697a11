"""The one thread set-up of the viewer's level-0 measurements in a brick-cache scene.

A brick-cache scene's state holds a coarse level of the file; the figures a clinician reads —
the Objects tab's mL (:mod:`tagcast.viewer.level0_volumes`), the Edit tab's statistics table
(:mod:`tagcast.viewer.level0_stats`) and a box's or circle's statistics drawn in a slice
(:mod:`tagcast.viewer.level0_region`) — are measured again on level 0, read chunk by chunk on a
thread so that no frame waits for the disk.  :class:`Level0Job` is that thread: ``result`` once
done (None before), ``fraction`` measured so far, ``error`` (one line) when it failed,
:meth:`cancel` (checked after every chunk) when what it measures is no longer shown, and
:meth:`wait` for tests.  :func:`chunk_boxes` walks a level's chunks (inside a box) in order.
"""

from __future__ import annotations

import threading


class Cancelled(Exception):
    """Raised inside a job's measurement after :meth:`Level0Job.cancel`."""


class Level0Job:
    """A measurement of level 0 on its own thread; a subclass gives :meth:`measure` and calls
    :meth:`_start` at the end of its ``__init__``."""

    #: the thread's name (a subclass's own, so a stack dump says which job it is)
    thread_name = "tagcast-level0"

    def __init__(self):
        self.result = None
        self.fraction = 0.0
        self.error: str | None = None
        self._cancelled = False
        self._thread = threading.Thread(target=self._run, name=self.thread_name, daemon=True)

    def measure(self, progress):
        """The measurement (on the job's thread); ``progress(fraction)`` after each chunk."""
        raise NotImplementedError

    def _start(self) -> None:
        self._thread.start()

    def _run(self) -> None:
        from tagcast.errors import TagcastError

        try:
            result = self.measure(self._progress)
        except Cancelled:
            return
        except (TagcastError, OSError, ValueError) as err:
            self.error = " ".join(str(err).split())
            return
        self.fraction, self.result = 1.0, result

    def _progress(self, fraction: float) -> None:
        if self._cancelled:
            raise Cancelled
        self.fraction = fraction

    def cancel(self) -> None:
        """Stop after the chunk being read (its result is never set)."""
        self._cancelled = True

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def wait(self, timeout: float | None = None) -> bool:
        """Until done (tests); False on timeout."""
        self._thread.join(timeout)
        return not self._thread.is_alive()


def chunk_boxes(shape, chunks, box=None):
    """The chunk-aligned boxes (x, y, z slices) of a level of ``shape`` with ``chunks``, in
    order; with ``box`` (slices), only the parts of the chunks inside it."""
    box = box or tuple(slice(0, int(n)) for n in shape)
    starts = [range(b.start - b.start % c, b.stop, c) for b, c in zip(box, chunks)]
    for x in starts[0]:
        for y in starts[1]:
            for z in starts[2]:
                yield tuple(slice(max(s, b.start), min(s + c, b.stop))
                            for s, c, b in zip((x, y, z), chunks, box))
