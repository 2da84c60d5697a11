"""Where numba keeps its compiled-kernel cache: the one place that decides.

Every numba kernel of tagcast is ``@njit(cache=True)`` (the first call after the first run is
then cheap).  numba looks for a writable cache folder when the decorator runs — the
``__pycache__`` beside the source, then the user-wide cache (``~/.cache/numba``) — and when
neither is writable (an unprivileged user with no writable HOME and a read-only install, as in a
container) it raises "cannot cache function …" at import.  Each module with kernels imports
this one first; :func:`ensure_cache_for` then, if numba would find no folder, points numba at a
private folder under the system temporary directory, and if even that is not writable turns
caching off (the kernels are compiled on each run instead: slower start, same results).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

#: what :func:`ensure_cache_for` decided last: "default", "temporary" or "uncached"
decision = "default"


def _writable(folder: Path) -> bool:
    """numba's own test: the folder can be created and takes a temporary file."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
        return True
    except OSError:
        return False


def _user_cache_dir() -> Path | None:
    try:
        from numba.misc.appdirs import AppDirs

        return Path(AppDirs(appname="numba", appauthor=False).user_cache_dir)
    except Exception:  # noqa: BLE001 - numba moved it: only the fallback check is lost
        return None


def _private_temp_dir() -> Path | None:
    """``$TMPDIR/tagcast-numba-<uid>``, ours alone (a folder another user made is not used)."""
    try:
        base = Path(tempfile.gettempdir())
    except (OSError, FileNotFoundError):
        return None
    folder = base / f"tagcast-numba-{os.getuid() if hasattr(os, 'getuid') else 'user'}"
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
        if hasattr(os, "getuid") and folder.stat().st_uid != os.getuid():
            folder = Path(tempfile.mkdtemp(prefix="tagcast-numba-"))
    except OSError:
        return None
    return folder if _writable(folder) else None


def _disable_caching() -> None:
    """Make ``cache=True`` a no-op: numba compiles the kernels in memory on each run."""
    from numba.core.dispatcher import Dispatcher

    Dispatcher.enable_caching = lambda self: None


def ensure_cache_for(source_file: str) -> str:
    """Make sure numba can cache the kernels defined in ``source_file``; returns the decision.

    Call it before the module's ``@njit(cache=True)`` decorators run.  Nothing changes when
    numba's own locations work (``NUMBA_CACHE_DIR`` if set and writable, the ``__pycache__``
    beside the source, or the user-wide cache)."""
    global decision
    import numba

    configured = numba.config.CACHE_DIR
    if configured and _writable(Path(configured)):
        return decision
    if not configured:
        if _writable(Path(source_file).resolve().parent / "__pycache__"):
            return decision
        user = _user_cache_dir()
        if user is not None and _writable(user):
            return decision
    folder = _private_temp_dir()
    if folder is not None:
        numba.config.CACHE_DIR = str(folder)
        os.environ["NUMBA_CACHE_DIR"] = str(folder)  # worker processes decide the same
        decision = "temporary"
    else:
        _disable_caching()
        decision = "uncached"
    return decision
