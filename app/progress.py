"""Reading progress and cancel: a hook the readers report to while they read a file.

A compressed file (``.nii.gz``, gzip/bzip2 NRRD, compressed TIFF) cannot be memory-mapped: it is
read and decompressed once, whole, which takes seconds for a big scan.  While a hook is set
(:func:`reporting`, per thread: the viewer's loading job sets its own), those readers read
through :class:`ProgressReader`, which calls ``hook(path, done, total)`` with the bytes of the
file consumed so far (pages, for a TIFF stack) — never decreasing, ending with ``done == total``.  The hook may raise
:class:`Cancelled` to stop the read; the exception goes up through the reader untouched
(nothing is kept, nothing was written).

Work after the read reports to the same hook under a *stage* (:func:`stage`, read by the hook
with :func:`current_stage`; "reading" by default): building a coarser pyramid level of a big
file (:func:`tagcast.model.pyramid.cached_level`) reports the voxels halved so far as
``"building level 2 of"`` the file, so the user sees that step rather than a read stuck at
100 %, and its Cancel is honoured between slabs.  Each (stage, path) goes from 0 to ``total``.

:class:`StderrProgress` is the CLI's hook: silent for reads under a second, then one line on
stderr that updates in place on a terminal (every 25 % as separate lines otherwise).
"""

from __future__ import annotations

import contextvars
import io
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Callable

Hook = Callable[[str, int, int], None]

_HOOK: contextvars.ContextVar[Hook | None] = contextvars.ContextVar("tagcast_read_progress", default=None)

#: what the reports are of, when no :func:`stage` says otherwise
READING = "reading"

_STAGE: contextvars.ContextVar[str] = contextvars.ContextVar("tagcast_progress_stage", default=READING)


class Cancelled(BaseException):
    """Reading was cancelled by the progress hook (the viewer's Cancel).

    A BaseException, like KeyboardInterrupt: the format libraries' (and our readers')
    ``except Exception`` must not turn a Cancel into a "corrupt file" error."""


@contextmanager
def reporting(hook: Hook | None):
    """Within the block (this thread or task), readers report to ``hook(path, done, total)``."""
    token = _HOOK.set(hook)
    try:
        yield hook
    finally:
        _HOOK.reset(token)


def current_hook() -> Hook | None:
    """The hook set by :func:`reporting` here, or None."""
    return _HOOK.get()


@contextmanager
def stage(what: str):
    """Within the block, reports to the hook are of ``what`` (e.g. ``"building level 1 of"``),
    which a hook shows before the file's name (:func:`current_stage`)."""
    token = _STAGE.set(str(what))
    try:
        yield
    finally:
        _STAGE.reset(token)


def current_stage() -> str:
    """What the reports made here are of: :data:`READING`, or what :func:`stage` set."""
    return _STAGE.get()


class ProgressReader(io.RawIOBase):
    """A read-only binary file that reports how far into it reading has got.

    Parameters
    ----------
    fh : binary file
        The open file; closed with this object.
    path : str
        Shown by the hook.
    hook : callable
        ``hook(path, done, total)``; called after every read (and once at 0).
    total : int, optional
        Bytes in all (default: the file's size).
    """

    def __init__(self, fh, path, hook: Hook, *, total: int | None = None):
        super().__init__()
        self._fh = fh
        self.path = str(path)
        self._hook = hook
        self.total = int(total if total is not None else Path(path).stat().st_size)
        self._done = 0
        hook(self.path, 0, self.total)

    def _report(self) -> None:
        pos = min(self._fh.tell(), self.total)
        if pos > self._done:          # a seek back (a header read twice) never moves it back
            self._done = pos
            self._hook(self.path, self._done, self.total)

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def readinto(self, buffer) -> int:
        n = self._fh.readinto(buffer)
        self._report()
        return n

    def read(self, size: int = -1) -> bytes:
        data = self._fh.read(size)
        self._report()
        return data

    def seek(self, offset: int, whence: int = io.SEEK_SET) -> int:
        return self._fh.seek(offset, whence)

    def tell(self) -> int:
        return self._fh.tell()

    def finish(self) -> None:
        """Report the whole file read (a reader that stopped before the file's end, e.g. at
        trailing padding, still ends at 100 %)."""
        if self._done < self.total:
            self._done = self.total
            self._hook(self.path, self.total, self.total)

    def close(self) -> None:
        if not self.closed:
            self._fh.close()
        super().close()


def open_for_reading(path, hook: Hook | None = None):
    """``open(path, "rb")``, through a :class:`ProgressReader` when a hook is set (``hook`` or
    the one :func:`reporting` set)."""
    hook = hook if hook is not None else current_hook()
    fh = open(path, "rb")
    if hook is None:
        return fh
    return ProgressReader(fh, path, hook)


class StderrProgress:
    """The CLI's progress hook: ``tagcast: reading NAME  42 %`` on stderr after ``delay`` s
    (``building level 1 of NAME`` and so on for a :func:`stage` after the read).

    On a terminal the line is rewritten in place (at most 10 times a second) and ended when the
    file is read; elsewhere (a log) a line is written at each 25 % step.  Reads that finish
    within ``delay`` print nothing.
    """

    #: seconds of silence before the first line
    DELAY = 1.0

    def __init__(self, stream=None, *, delay: float | None = None, clock=time.monotonic):
        self.stream = stream if stream is not None else sys.stderr
        self.delay = float(self.DELAY if delay is None else delay)
        self.clock = clock
        self._path = None
        self._stage = None
        self._start = 0.0
        self._shown = False
        self._last = -1.0
        self._step = -1

    def __call__(self, path: str, done: int, total: int) -> None:
        what = current_stage()
        if path != self._path or what != self._stage or done == 0:   # a new file or step
            self._path, self._stage = path, what
            self._start, self._shown, self._last, self._step = self.clock(), False, -1.0, -1
        now = self.clock()
        if now - self._start < self.delay:
            return
        frac = done / total if total > 0 else 1.0
        name = Path(path).name
        tty = bool(getattr(self.stream, "isatty", lambda: False)())
        if tty:
            if done < total and now - self._last < 0.1:
                return
            self.stream.write(f"\rtagcast: {what} {name} {frac * 100:3.0f} %")
            if done >= total:
                self.stream.write("\n")
        else:
            step = int(frac * 4)
            if step <= self._step:
                return
            self._step = step
            self.stream.write(f"tagcast: {what} {name} {frac * 100:.0f} %\n")
        self._shown = True
        self._last = now
        self.stream.flush()
