"""Opening files in tests the way the panel does: through the background loader
(:mod:`tagcast.viewer.loading`), waited for on this thread."""

from __future__ import annotations

from tagcast.errors import TagcastError
from tagcast.viewer import loading


def open_file(state, path, kind: str = "path") -> None:
    """Read ``path`` with the File tab's job — ``kind`` "volume", "labels" (for the open volume)
    or "path" (what a drop opens: a LUT, labels for the open volume, or a volume) — and apply it;
    a failure raises the one line the error popup would show (the scene stays as it was)."""
    job = loading.start_load(state, kind, str(path))
    job.wait()
    if not loading.apply_loaded(state, job):
        raise TagcastError(state.error or f"{path}: not opened")
