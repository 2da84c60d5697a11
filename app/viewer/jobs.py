"""Work on a background thread for the viewer: progress, Cancel, a result or a one-line error.

:class:`BackgroundJob` is what the segmentation run, the file loads and the Segment editor's
jobs share (the editor's through :class:`ProgressJob`: one progress fraction): ``start()`` runs :meth:`BackgroundJob._work` on a daemon thread; the UI thread
polls ``done`` / ``result`` / ``error`` every frame (the heavy kernels are numpy/numba that release
the GIL, so the UI stays responsive); ``cancel()`` sets the flag the work polls.  A result that
arrives after Cancel is dropped.  Errors become one line for the panel: a TagcastError or the
backend's SegmentationError as ``"<what>: <message>"``, anything else as ``"<what> failed:
<type>: <message>"`` with the traceback kept in ``traceback``.
"""

from __future__ import annotations

import threading
import time
import traceback as _traceback
from dataclasses import dataclass, field
from typing import ClassVar

from tagcast.errors import TagcastError

_CANCELLED = ("Cancelled", "CancelledError")   # segmentation.Cancelled has no app import


@dataclass(kw_only=True)
class BackgroundJob:
    """Base of the viewer's background jobs (subclasses set ``what`` and write ``_work``)."""

    what: ClassVar[str] = "job"
    result: object = None
    error: str | None = None
    traceback: str | None = None
    cancelled: bool = False
    started: float = 0.0
    finished: float | None = None
    _cancel: threading.Event = field(default_factory=threading.Event)
    _thread: threading.Thread | None = None

    def start(self):
        """Run the work on a daemon thread; returns the job."""
        self.started = time.monotonic()
        self._thread = threading.Thread(target=self._run, name=f"tagcast-{self.what}", daemon=True)
        self._thread.start()
        return self

    def _work(self):
        """The work itself, on the thread; returns the result (polls ``self._cancel``)."""
        raise NotImplementedError

    def _succeeded(self) -> None:
        """Called on the thread when the work finished without Cancel (progress to 100 %)."""

    def _run(self) -> None:
        try:
            res = self._work()
            if self._cancel.is_set():
                self.cancelled = True
            else:
                self.result = res
                self._succeeded()
        except Exception as err:  # noqa: BLE001 - shown in the panel, the viewer keeps running
            name = type(err).__name__
            if name in _CANCELLED:
                self.cancelled = True
            elif isinstance(err, TagcastError) or name == "SegmentationError":
                self.error = f"{self.what}: {err}"
            else:
                self.error = f"{self.what} failed: {name}: {err}"
                self.traceback = _traceback.format_exc()
        finally:
            self.finished = time.monotonic()

    def cancel(self) -> None:
        """Ask the work to stop at its next check."""
        self._cancel.set()

    @property
    def stopped(self) -> bool:
        """Cancelled — also when Cancel came after the work finished but before its result was
        taken (the result is dropped then too)."""
        return self.cancelled or self._cancel.is_set()

    @property
    def done(self) -> bool:
        return self.finished is not None

    @property
    def running(self) -> bool:
        return self._thread is not None and not self.done

    def wait(self, timeout: float | None = None) -> bool:
        """Join the thread (up to ``timeout`` s); True when the job is done."""
        if self._thread is not None:
            self._thread.join(timeout)
        return self.done


@dataclass(kw_only=True)
class ProgressJob(BackgroundJob):
    """``fn(progress, cancel)`` on a thread, reporting one ``fraction`` (0–1): the base of the
    Segment editor's jobs (the grow, a big islands operation).  ``fn`` calls ``progress(f)`` as
    it goes and polls ``cancel()``; the result is what ``fn`` returns."""

    fn: object
    fraction: float = 0.0
    note: str = ""      # what the bar says after the percentage (e.g. that kernels compile first)

    def _progress(self, fraction) -> None:
        self.fraction = float(min(max(float(fraction), 0.0), 1.0))

    def _work(self):
        return self.fn(self._progress, self._cancel.is_set)

    def _succeeded(self) -> None:
        self.fraction = 1.0
