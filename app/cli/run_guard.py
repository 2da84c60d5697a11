"""How a command's failure reaches the user: one ``tagcast: error: …`` line, never a traceback.

:func:`guarded` runs a sub-command and turns

- :class:`~tagcast.errors.TagcastError` into its line, exit 2;
- what the machine ran out of (``MemoryError``, a full disk ``ENOSPC``, a quota, a file name
  too long, permissions met while writing) into a line saying so, exit 2 — these are not bugs;
- Ctrl+C (SIGINT) and SIGTERM into "interrupted/stopped; no output was written", exit 130/143
  (the shell's convention, so scripts can tell an interruption from bad input).  SIGTERM is
  turned into an exception so that the atomic writers remove their temporaries on the way out;
- anything else into a one-line internal error, exit 1 (``--debug`` shows the traceback).

Claims on outputs (:mod:`tagcast.output_claim`) are released on every way out.  numpy's
RuntimeWarnings, libraries' deprecation notices (DeprecationWarning, PendingDeprecationWarning,
FutureWarning: for the developers of the code that calls them, and nothing a user can act on —
numcodecs forces its crc32c notice on with a ``once`` filter of its own, so they are dropped where
warnings are shown, not by a filter) and asyncio's "Task was destroyed" noise (zarr's event loop
after an error) are kept off stderr: the one line says what matters.  ``--debug`` shows them.
"""

from __future__ import annotations

import errno
import logging
import signal
import sys
import threading
import warnings

from tagcast.errors import TagcastError

_RESOURCE_ERRNOS = {errno.ENOSPC: "the disk is full", errno.EDQUOT: "the disk quota is exceeded",
                    errno.ENAMETOOLONG: "a file name is too long for the file system",
                    errno.EACCES: "permission denied", errno.EROFS: "the file system is read-only",
                    errno.EMFILE: "too many open files", errno.ENOMEM: "out of memory"}


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread (a KeyboardInterrupt, so cleanup paths run)."""


def _on_sigterm(signum, frame):  # noqa: ARG001 - signal handler signature
    raise Terminated()


_NOTICES = (DeprecationWarning, PendingDeprecationWarning, FutureWarning)


def _without_notices(show):
    """``warnings.showwarning`` that drops deprecation notices and passes the rest to ``show``."""
    def showwarning(message, category, filename, lineno, file=None, line=None):
        if not issubclass(category, _NOTICES):
            show(message, category, filename, lineno, file, line)
    return showwarning


def guarded(func, args, *, debug: bool = False) -> int:
    """Run ``func(args)`` and return the exit status (see the module docstring)."""
    from tagcast.output_claim import release_all
    from tagcast.progress import StderrProgress, reporting

    old_term = None
    if threading.current_thread() is threading.main_thread():
        old_term = signal.signal(signal.SIGTERM, _on_sigterm)
    logging.getLogger("asyncio").setLevel(logging.CRITICAL)
    try:
        from tagcast._numba_cache import guard_cache_loads, guard_cache_writes

        guard_cache_writes()      # a full or read-only kernel cache is a warning, not a failure
        guard_cache_loads()       # ... and an entry that cannot be loaded a cache miss
    except ImportError:
        pass
    try:
        with warnings.catch_warnings():
            if not debug:
                warnings.simplefilter("ignore", RuntimeWarning)
                warnings.showwarning = _without_notices(warnings.showwarning)
            with reporting(StderrProgress()):   # a long read says how far it is
                return int(func(args) or 0)
    except TagcastError as err:
        if debug:
            raise
        return _say(str(err), 2)
    except Terminated:
        return _say("stopped by SIGTERM; no output was written", 143)
    except KeyboardInterrupt:
        return _say("interrupted (Ctrl+C); no output was written", 130)
    except MemoryError:
        if debug:
            raise
        hint = (" (render/view: a smaller --gpu-budget picks a coarser level)"
                if getattr(args, "command", "") in ("render", "view") else "")
        return _say("out of memory: the data (or the work on it) needs more memory than this "
                    "machine or its limits (ulimit -v) allow; try a smaller file, a coarser "
                    f"level{hint} or a machine with more memory", 2)
    except OSError as err:
        if debug or err.errno not in _RESOURCE_ERRNOS:
            if debug:
                raise
            return _internal(err)
        where = f"{err.filename}: " if err.filename else ""
        hint = {errno.ENOSPC: "; nothing was written — free some space or choose another place",
                errno.EDQUOT: "; nothing was written — free some space or choose another place",
                errno.ENAMETOOLONG: "; choose a shorter name",
                errno.EMFILE: "; raise the limit (ulimit -n) or open fewer files"}.get(err.errno, "")
        return _say(f"{where}{_RESOURCE_ERRNOS[err.errno]}{hint}", 2)
    except Exception as err:  # noqa: BLE001 - last line of defence: never a bare traceback
        if debug:
            raise
        return _internal(err)
    finally:
        from tagcast.atomic import remove_own_temporaries

        remove_own_temporaries()   # threads of an interrupted write may have recreated one
        release_all()
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)


def _say(message: str, status: int) -> int:
    sys.stderr.write(f"tagcast: error: {' '.join(message.split())}\n")
    return status


def _internal(err: BaseException) -> int:
    return _say(f"internal error ({type(err).__name__}: {' '.join(str(err).split())}); rerun "
                "with --debug and report it", 1)
