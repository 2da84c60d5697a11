"""The UI wrapper: a failing action becomes the error popup, never a crash. (A section of the
panel's actions: :mod:`tagcast.viewer.actions`.)"""

from __future__ import annotations

from tagcast.errors import TagcastError
from tagcast.model.state import ViewerState


def report(state: ViewerState, fn, *args, **kw):
    """Run an action; a TagcastError (or an OS error) becomes the error popup, never a crash."""
    try:
        return fn(state, *args, **kw)
    except TagcastError as err:
        state.error = str(err)
    except OSError as err:
        state.error = f"{getattr(err, 'filename', '') or ''}: {err.strerror or err}".lstrip(": ")
    return None
