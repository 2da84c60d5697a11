"""Segmentation in a background thread, with per-phase progress and cancel, for the viewer.

The UI thread starts a :class:`SegmentJob`, polls :attr:`SegmentJob.phases` / :attr:`done`
every frame (the UI stays responsive: the heavy kernels are numpy/numba that release the GIL),
and, when it finished, takes :attr:`result` and hands it to
:func:`tagcast.viewer.actions.scene.replace_labels` (undoable).  ``cancel()`` sets a flag that the pipeline
checks between phases and inside its long loops.

:func:`preview_slice` is the fast 2D run on the current axial slice ("preview on this slice");
it runs synchronously (a 2D slice takes well under a second).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from tagcast.errors import TagcastError
from tagcast.viewer.jobs import BackgroundJob


@dataclass
class JobPhase:
    name: str
    fraction: float = 0.0
    started: float = 0.0


@dataclass
class SegmentJob(BackgroundJob):
    """One run of ``segmentation.segment`` on a thread, with per-phase progress.

    ``segment_fn`` defaults to :func:`segmentation.segment`; tests pass a small fake to check
    the threading, progress and cancel plumbing without the real pipeline.
    """

    what: ClassVar[str] = "segmentation"
    image: np.ndarray
    k: int
    params: object = None
    spacing: tuple | None = None
    mask: np.ndarray | None = None
    segment_fn: object = None
    phases: list = field(default_factory=list)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def _progress(self, phase: str, fraction: float) -> None:
        with self._lock:
            if not self.phases or self.phases[-1].name != phase:
                if self.phases:
                    self.phases[-1].fraction = 1.0
                self.phases.append(JobPhase(str(phase), 0.0, time.monotonic()))
            self.phases[-1].fraction = float(min(max(fraction, 0.0), 1.0))

    def _work(self):
        fn = self.segment_fn
        if fn is None:
            from tagcast.segmentation import segment as fn
        kw = dict(k=self.k, params=self.params, spacing=self.spacing, mask=self.mask,
                  progress=self._progress, cancel=self._cancel.is_set)
        return fn(self.image, **{k: v for k, v in kw.items() if v is not None})

    def _succeeded(self) -> None:
        with self._lock:
            if self.phases:
                self.phases[-1].fraction = 1.0

    def snapshot(self) -> list[tuple[str, float]]:
        """(phase name, fraction) so far, safe to read from the UI thread."""
        with self._lock:
            return [(p.name, p.fraction) for p in self.phases]


def preview_slice(image2d: np.ndarray, k: int, params=None, *, spacing=None, segment_fn=None):
    """Segment one 2D slice synchronously; returns the SegmentResult."""
    if segment_fn is None:
        from tagcast.segmentation import segment as segment_fn
    kw = dict(k=k, params=params, spacing=spacing)
    return segment_fn(np.ascontiguousarray(image2d), **{a: b for a, b in kw.items() if b is not None})


def som_image(codebook: np.ndarray, size: int = 160) -> np.ndarray:
    """The trained SOM map as an RGBA picture: (rows, cols, d) codebook → grey (d = 1) or the
    first three features as RGB, each normalised to [0, 255], upscaled to about ``size`` px."""
    cb = np.asarray(codebook, np.float32)
    if cb.ndim == 2:  # (rows*cols, d) is ambiguous; assume a square map
        n = int(round(np.sqrt(cb.shape[0])))
        if n * n != cb.shape[0]:
            raise TagcastError(f"SOM codebook of {cb.shape[0]} nodes is not a square map")
        cb = cb.reshape(n, n, -1)
    if cb.ndim != 3:
        raise TagcastError(f"SOM codebook must be (rows, cols, features), got shape {cb.shape}")
    feats = cb[..., :3] if cb.shape[2] >= 3 else np.repeat(cb[..., :1], 3, axis=2)
    lo, hi = feats.min(axis=(0, 1)), feats.max(axis=(0, 1))
    rgb = ((feats - lo) / np.where(hi > lo, hi - lo, 1.0) * 255 + 0.5).astype(np.uint8)
    rep = max(1, size // max(cb.shape[:2]))
    rgb = np.repeat(np.repeat(rgb, rep, axis=0), rep, axis=1)
    out = np.full(rgb.shape[:2] + (4,), 255, np.uint8)
    out[..., :3] = rgb
    return out
