"""Where numba keeps its compiled-kernel cache: decided once, when ``tagcast`` is imported.

Every numba kernel of tagcast is ``@njit(cache=True)`` (the first call after the first run is
then cheap).  numba looks for a writable cache folder when each decorator runs — the
``__pycache__`` beside the source, then the user-wide cache (``~/.cache/numba``) — and when
neither is writable (an unprivileged user with no writable HOME and a read-only install, as in a
container) it raises "cannot cache function …" at import.  ``tagcast/__init__.py`` calls
:func:`configure` before any kernel module can be imported (every one of them lives inside the
package, ``tagcast.segmentation`` included): if numba would find no folder, it points numba at a
private folder under the system temporary directory (``NUMBA_CACHE_DIR``, inherited by worker
processes), and if even that is not writable it turns caching off — the kernels are then
compiled on each run: a slower start, the same results.  Standard library only, so
``import tagcast`` stays cheap; numba is imported only in that last case.
"""

from __future__ import annotations

import importlib.util
import os
import sys
import tempfile
from pathlib import Path

#: what :func:`configure` decided: "default", "temporary" or "uncached"
decision = "default"


def _writable(folder: Path | None) -> bool:
    """numba's own test: the folder can be created and takes a temporary file."""
    if folder is None:
        return False
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
        return True
    except OSError:
        return False


def _package_folders() -> list[Path]:
    """The folders of tagcast's modules (the segmentation backend may be mapped elsewhere)."""
    roots = [Path(__file__).resolve().parent]
    try:
        spec = importlib.util.find_spec("tagcast.segmentation")
        roots += [Path(p) for p in (spec.submodule_search_locations or [])] if spec else []
    except (ImportError, ValueError):
        pass
    folders = []
    for root in roots:
        folders.append(root)
        try:
            folders += [p for p in root.iterdir() if p.is_dir() and (p / "__init__.py").exists()]
        except OSError:
            pass
    return folders


def _user_cache_dir() -> Path | None:
    """numba's user-wide cache folder (its appdirs rule), without importing numba."""
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "numba"
    if os.name == "posix":
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        return Path(base) / "numba"
    try:
        from numba.misc.appdirs import AppDirs

        return Path(AppDirs(appname="numba", appauthor=False).user_cache_dir)
    except Exception:  # noqa: BLE001 - no numba, or it moved: treat as not writable
        return None


def _private_temp_dir() -> Path | None:
    """``$TMPDIR/tagcast-numba-<uid>``, ours alone (a folder another user made is not used)."""
    try:
        base = Path(tempfile.gettempdir())
        uid = os.getuid() if hasattr(os, "getuid") else None
        folder = base / f"tagcast-numba-{uid if uid is not None else 'user'}"
        folder.mkdir(mode=0o700, exist_ok=True)
        if uid is not None and folder.stat().st_uid != uid:
            folder = Path(tempfile.mkdtemp(prefix="tagcast-numba-"))
    except OSError:
        return None
    return folder if _writable(folder) else None


def _disable_caching() -> None:
    """Make ``cache=True`` a no-op: numba compiles the kernels in memory on each run."""
    from numba.core.dispatcher import Dispatcher

    Dispatcher.enable_caching = lambda self: None


def configure() -> str:
    """Make sure numba can cache tagcast's kernels; returns the decision (see module docstring).

    Nothing changes when numba's own locations work: ``NUMBA_CACHE_DIR`` if set and writable,
    else the ``__pycache__`` folders beside the sources, else the user-wide cache."""
    global decision
    configured = os.environ.get("NUMBA_CACHE_DIR")
    if configured:
        if _writable(Path(configured)):
            return decision
    elif all(_writable(f / "__pycache__") for f in _package_folders()) or _writable(_user_cache_dir()):
        return decision
    folder = _private_temp_dir()
    if folder is not None:
        os.environ["NUMBA_CACHE_DIR"] = str(folder)  # numba reads it at import; workers inherit it
        if "numba" in sys.modules:                   # imported before tagcast: tell it directly
            sys.modules["numba"].config.CACHE_DIR = str(folder)
        decision = "temporary"
    else:
        _disable_caching()
        decision = "uncached"
    return decision
