"""Where numba keeps its compiled-kernel cache: decided once, when ``tagcast`` is imported.

Every numba kernel of tagcast is ``@njit(cache=True)`` (the first call after the first run is
then cheap).  ``tagcast/__init__.py`` calls :func:`configure` before any kernel module can be
imported (every one of them lives inside the package, ``tagcast.segmentation`` included).  Unless
the user set ``NUMBA_CACHE_DIR`` to a writable folder, numba is pointed (``NUMBA_CACHE_DIR``,
inherited by worker processes) at tagcast's own folder for this release and numba version,
``~/.cache/tagcast/numba<numba version>-tagcast<version>`` — not numba's default
``__pycache__`` beside the sources, where kernels cached under an older module layout are loaded again and fail (see
:func:`_versioned_cache_dir`), and which a read-only install cannot write.  With no writable home
(an unprivileged user in a container) it is a private folder under the system temporary
directory; if even that is not writable caching is turned off — the kernels are then compiled on
each run: a slower start, the same results.  Standard library only, so ``import tagcast`` stays
cheap; numba is imported only in that last case.
"""

from __future__ import annotations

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


def _numba_version() -> str:
    """The installed numba's version from its package metadata (numba is not imported)."""
    try:
        from importlib.metadata import version

        return version("numba")
    except Exception:  # noqa: BLE001 - no metadata (a vendored numba): one folder for all
        return ""


def _versioned_cache_dir(version: str) -> Path | None:
    """``<user cache>/tagcast/numba<numba version>-tagcast<version>``: tagcast's own, one per
    release and numba version.

    Per numba version because an index written by another numba is discarded whole and
    rewritten: two environments of one checkout (CI's lower-bounds venv with numba 0.59 and the
    system's 0.68) took turns invalidating each other's kernels, so every other run compiled all
    of them again (33 s instead of 2.3 s for a 48³ segment).

    Kept apart from the ``__pycache__`` beside the sources on purpose: numba's index there is
    keyed by the source file's time stamp only, and a kernel cached under another module name (the
    backend was the top-level ``segmentation`` before it became ``tagcast.segmentation``) is
    unpickled from it and fails with "No module named 'segmentation'" whenever the file itself did
    not change.  A folder per version never holds kernels of another layout."""
    user = _user_cache_dir()
    return None if user is None else user.parent / "tagcast" / f"numba{_numba_version()}-tagcast{version}"


def _use_folder(folder: Path) -> None:
    os.environ["NUMBA_CACHE_DIR"] = str(folder)  # numba reads it at import; workers inherit it
    if "numba" in sys.modules:                   # imported before tagcast: tell it directly
        sys.modules["numba"].config.CACHE_DIR = str(folder)


def configure(version: str = "dev") -> str:
    """Give numba a writable cache folder for tagcast's kernels; returns the decision ("user",
    "temporary", "uncached", or "default" when ``NUMBA_CACHE_DIR`` is set and writable)."""
    global decision
    configured = os.environ.get("NUMBA_CACHE_DIR")
    if configured and _writable(Path(configured)):
        return decision
    user = _versioned_cache_dir(version)
    if user is not None and _writable(user):
        _use_folder(user)
        decision = "user"
        return decision
    temporary = _private_temp_dir()
    if temporary is not None:
        _use_folder(temporary)
        decision = "temporary"
        return decision
    _disable_caching()
    decision = "uncached"
    return decision


_save_failed: list[str] = []


def guard_cache_writes(warn=None) -> None:
    """Make a failing cache write (a full disk, a folder turned read-only, a quota) a warning:
    numba raises it from inside the compile, so every command that compiles a kernel failed.
    The kernel is still compiled and used; caching stops for the rest of the run."""
    import contextlib
    import errno as _errno

    from numba.core import caching

    if getattr(caching.Cache, "_tagcast_guarded", False):
        return
    say = warn or (lambda text: sys.stderr.write(f"tagcast: warning: {text}\n"))

    @contextlib.contextmanager
    def guarded(self):
        try:
            yield
        except OSError as err:
            if not _save_failed:
                _save_failed.append(str(err))
                why = os.strerror(err.errno) if err.errno else str(err)
                full = " (the disk is full)" if err.errno == _errno.ENOSPC else ""
                say(f"numba's kernel cache {getattr(self, '_cache_path', '')} cannot be written: "
                    f"{why}{full}; kernels are compiled on each run instead")
            self.enable_caching = False
            with contextlib.suppress(Exception):
                self._impl.locator.ensure_cache_path = lambda: None

    caching.Cache._guard_against_spurious_io_errors = guarded
    caching.Cache._tagcast_guarded = True


_load_failed: list[str] = []


def guard_cache_loads(warn=None) -> None:
    """Make a cached kernel that cannot be loaded a cache miss: numba compiles it again and its
    entry is rewritten.  A script that imports tagcast's sources by their folder's name
    (``app.renderer.skip_cells``, ``segmentation._kernels``) caches kernels whose environment
    names that module; every tagcast process then failed on them ("No module named 'app'", in
    the viewer "this frame failed") until someone deleted the entries by hand."""
    from numba.core import caching

    if getattr(caching.Cache, "_tagcast_load_guarded", False):
        return
    say = warn or (lambda text: sys.stderr.write(f"tagcast: warning: {text}\n"))
    load = caching.Cache._load_overload

    def load_or_miss(self, sig, target_context):
        try:
            return load(self, sig, target_context)
        except Exception as err:  # noqa: BLE001 - unpickling runs arbitrary imports
            name = getattr(getattr(self, "_py_func", None), "__qualname__", "a kernel")
            if name not in _load_failed:
                _load_failed.append(name)
                why = " ".join(str(err).split())[:160] or type(err).__name__
                say(f"numba's cached {name} could not be loaded ({why}); compiling it again")
            return None

    caching.Cache._load_overload = load_or_miss
    caching.Cache._tagcast_load_guarded = True
    read_index = caching.IndexDataCacheFile._load_index

    def index_or_empty(self):
        """A damaged index file (truncated, overwritten: pickle's many errors) reads as an
        empty one, so the kernel compiles and the save that follows writes a sound index over
        it — the save read it too, and failed the command after the compile."""
        try:
            return read_index(self)
        except OSError:
            raise
        except Exception as err:  # noqa: BLE001 - unpickling garbage raises anything
            path = getattr(self, "_index_path", "an index")
            if path not in _load_failed:
                _load_failed.append(path)
                say(f"numba's cache index {path} is damaged ({type(err).__name__}); the "
                    "kernel is compiled again and the index rewritten")
            return {}

    caching.IndexDataCacheFile._load_index = index_or_empty


def uncached(kernels) -> list[str]:
    """The names of ``kernels`` (``(module, function)`` pairs of ``@njit(cache=True)`` kernels)
    that numba's cache holds no compiled entry for, for their current source: those compile on
    their first call (seconds to a minute each).  Reads the kernels' small index files, compiles
    nothing.  With caching off every kernel compiles on each run: all are returned; a kernel
    whose cache cannot be read (numba's internals moved) counts as cached — the check only
    decides whether to say that a wait is coming."""
    import importlib

    missing = []
    for module, name in kernels:
        if decision == "uncached":
            missing.append(f"{module.rsplit('.', 1)[-1]}.{name}")
            continue
        try:
            cache_file = getattr(importlib.import_module(module), name)._cache._cache_file
        except Exception:  # noqa: BLE001 - a numba without these internals: do not guess
            continue
        try:
            entries = cache_file._load_index()   # {} when absent or for older source
        except (AttributeError, TypeError):      # numba's internals moved: do not guess
            continue
        except Exception:  # noqa: BLE001 - a damaged index (pickle's many errors): numba
            entries = {}   # cannot load it, so the kernel compiles (guard_cache_loads)
        if not entries:
            missing.append(f"{module.rsplit('.', 1)[-1]}.{name}")
    return missing
