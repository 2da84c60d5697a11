"""The one way tagcast writes a file: never half-written, never silently overwritten.

The data goes to a hidden temporary file in the target folder, which replaces the target with
``os.replace`` only once it is complete (same folder, so the rename is atomic).  On failure the
temporary file is removed and an existing target is untouched.  An existing target is only
replaced with ``force=True`` (the CLI's ``--force``).  Files get the usual permissions (umask),
not the 0600 that ``tempfile.mkstemp`` would leave.

A folder (a mask folder: one file per object) is written the same way by
:func:`atomic_write_folder`: filled under a hidden temporary name beside the target, then renamed
onto it, so a reader never sees half of the masks.

A process killed mid-write (SIGKILL, power loss) cannot remove its temporary file, so the name
carries the writer's process id — ``.tagcast-p<pid>-<hex>-NAME`` — and every write removes the
temporaries of its folder whose writer is gone (or that are older than a day).  Commands call
:func:`check_writable` on every output before they start work, so a bad output path fails in
a second, not after a long computation.

A rename is atomic but not durable: after a power loss the file system may hold the new name
with none of its data (an empty or half manifest — ext4 and XFS write the data of a new file
seconds after the rename's journal entry).  So every write here is synced twice, as SQLite and
git do it: the temporary's data (each file of a folder or a store, and its folders) with
``fsync`` *before* the rename — a failing sync fails the write, the old file untouched — and the
target's folder *after* it, so that the rename itself is on disk when the call returns.  A file
system that cannot sync (some network and FUSE mounts: ``EINVAL``) is written as before.
"""

from __future__ import annotations

import atexit
import errno
import io
import os
import re
import secrets
import shutil
import time
from pathlib import Path
from typing import Callable

from tagcast.errors import TagcastError
from tagcast.output_claim import claim_output, process_alive, release_output, remove_stale_claims


_TEMP_NAME = re.compile(r"^\.tagcast-(?:p(\d+)-)?[0-9a-f]{8}-.+$")
STALE_AGE_S = 24 * 3600.0      # a temporary this old is stale whatever its process id says
LEGACY_STALE_AGE_S = 3600.0    # names without a process id (older tagcast): stale after an hour


_MADE: set[Path] = set()     # this process's temporaries (for remove_own_temporaries)


def _temp_path(target: Path) -> Path:
    tmp = target.parent / f".tagcast-p{os.getpid()}-{secrets.token_hex(4)}-{target.name}"
    _MADE.add(tmp)
    return tmp


def remove_own_temporaries(settle_s: float = 5.0) -> list[Path]:
    """Remove what is left of this process's temporaries (the last step of an interrupted
    command).  A write interrupted in the main thread may still have worker threads (dask's,
    writing zarr chunks) that recreate folders inside a temporary just removed, so each is
    removed again until it stays gone, for at most ``settle_s`` seconds; and once more at exit,
    after Python has joined those threads (``atexit`` runs after the thread pools finish)."""
    left = []
    end = time.monotonic() + settle_s
    for tmp in sorted(_MADE):
        while os.path.lexists(tmp):
            if tmp.is_dir() and not tmp.is_symlink():
                shutil.rmtree(tmp, ignore_errors=True)
            else:
                try:
                    tmp.unlink()
                except OSError:
                    pass
            if not os.path.lexists(tmp):
                break
            if time.monotonic() > end:
                left.append(tmp)
                break
            time.sleep(0.05)
    return left


atexit.register(remove_own_temporaries, 0.0)


def remove_stale_temporaries(folder, *, now: float | None = None) -> list[Path]:
    """Remove our temporary files in ``folder`` left by writers that died; returns what went.

    A temporary is stale when the process named in it no longer runs, when it is older than
    :data:`STALE_AGE_S`, or (names without a process id) older than :data:`LEGACY_STALE_AGE_S`.
    Failures (a read-only folder, a race with another cleaner) are ignored."""
    now = time.time() if now is None else now
    removed = []
    try:
        names = os.listdir(folder)
    except OSError:
        return removed
    for name in names:
        m = _TEMP_NAME.match(name)
        if m is None:
            continue
        path = Path(folder) / name
        try:
            age = now - path.lstat().st_mtime
            pid = m.group(1)
            if pid is None:
                stale = age > LEGACY_STALE_AGE_S
            else:
                stale = age > STALE_AGE_S or (int(pid) != os.getpid() and not process_alive(int(pid)))
            if stale:
                if path.is_dir() and not path.is_symlink():   # a folder write's temporary
                    shutil.rmtree(path)
                else:
                    path.unlink()
                removed.append(path)
        except OSError:
            continue
    return removed + remove_stale_claims(folder)


def check_writable(path, *, force: bool = False, what: str = "") -> Path:
    """Refuse, before any work, an output that :func:`atomic_write` could not write.

    Checks that ``path`` is not a folder, that its folder exists and takes a new file (a probe
    file is created and removed: catches read-only file systems and permissions), and that an
    existing file is only replaced with ``force``.  ``what`` names the output in the message
    (``"the --report file"``).  Returns the expanded path."""
    target = Path(path).expanduser()
    label = f" ({what})" if what else ""
    _check_file_target(target, force, label)
    _check_name_length(target, label)
    _probe_folder(target, label)
    claim_output(target)   # a second tagcast writing it now is refused (tagcast.output_claim)
    if target.exists() and not force:   # written by another run between the check and the claim
        release_output(target)
        _check_file_target(target, force, label)
    return target


def _check_file_target(target: Path, force: bool, label: str = "") -> None:
    """TagcastError for a folder, a missing parent folder, or an existing file without force."""
    if target.is_dir():
        raise TagcastError(f"is a folder{label}; give a file name to write", path=target)
    refuse_a_missing_folder(target, label)
    if target.exists() and not force:
        raise TagcastError(f"already exists{label}; use --force to overwrite it", path=target)


def refuse_a_missing_folder(target: Path, label: str = "") -> None:
    """TagcastError unless ``target``'s folder exists; a file where a folder of the path should
    be is named as such ("create it first" cannot be done there)."""
    parent = target.parent
    if parent.is_dir():
        return
    for above in (parent, *parent.parents):
        if above.exists() and not above.is_dir():
            raise TagcastError(f"is a file, not a folder, so {target.name} cannot be written "
                               f"under it{label}; give a path in a folder", path=above)
    raise TagcastError(f"the folder {parent} does not exist{label}; create it first", path=target)


#: longest output name: the file system's 255 bytes less the temporary's ``.tagcast-p<pid>-<hex>-``
MAX_NAME_BYTES = 255 - 40


def _check_name_length(target: Path, label: str) -> None:
    size = len(os.fsencode(target.name))
    if size > MAX_NAME_BYTES:
        raise TagcastError(f"the file name is {size} bytes long{label}; file systems allow 255 "
                           f"and tagcast needs room for its temporary name: use at most "
                           f"{MAX_NAME_BYTES}", path=target.parent / (target.name[:40] + "…"))


def _probe_folder(target: Path, label: str) -> None:
    """TagcastError unless a new entry can be made beside ``target``."""
    probe = _temp_path(target)
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        why = ("the file system is read-only" if err.errno == errno.EROFS
               else err.strerror or type(err).__name__)
        raise TagcastError(f"cannot write in {target.parent}{label}: {why}; choose another folder",
                           path=target) from None


FOLDER_FILE_SUFFIXES = (".nii.gz", ".nii")   # what a folder replaced with force may hold


def check_writable_folder(path, *, force: bool = False, what: str = "") -> Path:
    """Refuse, before any work, a folder output that :func:`atomic_write_folder` could not write.

    The parent folder must exist and take new entries; ``path`` must not be a file; an existing
    folder is replaced only when it is empty, or with ``force`` when it holds nothing but mask
    files (``.nii``/``.nii.gz``) — never a folder of other things (``-o ~/Desktop/ --force``
    must not delete a desktop).  Returns the expanded path."""
    target = Path(os.path.expanduser(str(path)).rstrip("/" + os.sep) or "/")
    label = f" ({what})" if what else ""
    if target.exists() and not target.is_dir():
        raise TagcastError(f"exists and is not a folder{label}; give a folder name for the masks",
                           path=target)
    refuse_a_missing_folder(target, label)
    if target.is_dir():
        entries = sorted(os.listdir(target))
        others = [n for n in entries if not n.lower().endswith(FOLDER_FILE_SUFFIXES)
                  or (target / n).is_dir()]
        if others:
            raise TagcastError(f"already exists and holds {others[0]!r}, which is not a mask "
                               f"file{label}; give a new folder name (an existing folder is "
                               "only replaced when it holds nothing but .nii/.nii.gz masks)",
                               path=target)
        if entries and not force:
            raise TagcastError(f"already exists{label}; use --force to replace its masks",
                               path=target)
    _check_name_length(target, label)
    _probe_folder(target, label)
    claim_output(target)
    return target


def _write_failure(err: BaseException) -> bool:
    """Whether ``err`` is a failure to write (an OSError: no space, read-only, permission…, or
    the writer's own one-line TagcastError), which becomes "could not write …; nothing was
    written".  Anything else — a Cancel (:class:`tagcast.progress.Cancelled`), Ctrl+C, SIGTERM,
    MemoryError, a bug — propagates as it is, after the clean-up."""
    return isinstance(err, (OSError, TagcastError))


def atomic_write_folder(path, write: Callable[[Path], None], *, force: bool = False) -> Path:
    """Call ``write(tmp_folder)`` to fill a new folder, then rename it onto ``path``.

    An existing target (see :func:`check_writable_folder`) is moved aside, the new folder
    renamed into place, then the old one removed: readers see the old masks or the new ones,
    never a mix.  On failure the temporary folder is removed and the target is untouched."""
    target = check_writable_folder(path, force=force)
    remove_stale_temporaries(target.parent)
    tmp = _temp_path(target)
    old = None
    try:
        tmp.mkdir()
        write(tmp)
        fsync_tree(tmp)
        if target.is_dir() and os.listdir(target):
            old = _temp_path(target)
            os.rename(target, old)
        os.replace(tmp, target)      # onto a missing or empty folder: one rename
    except BaseException as err:
        if old is not None and not target.exists():
            os.rename(old, target)   # put the old masks back
            old = None
        shutil.rmtree(tmp, ignore_errors=True)
        release_output(target)
        if not _write_failure(err):
            raise
        raise _could_not_write(err, target, "folder") from err
    fsync_folder(target.parent)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    release_output(target)
    return target


def atomic_write_store(path, write: Callable[[Path], None], *, force: bool = False) -> Path:
    """Fill a folder store (an OME-Zarr) by ``write(tmp)`` under ``.tagcast-p<pid>-<hex>-NAME``
    beside ``path``, then rename it into place; an existing store (replaced only with ``force``,
    which the caller has checked) is moved aside first and removed after.  A run killed by
    SIGKILL leaves the temporary; the next write into the folder removes it."""
    target = Path(path)
    remove_stale_temporaries(target.parent)
    tmp = _temp_path(target)
    try:
        write(tmp)
        fsync_tree(tmp)
        if target.exists() and force:
            old = _temp_path(target)
            os.replace(target, old)
            os.replace(tmp, target)
            fsync_folder(target.parent)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, target)
            fsync_folder(target.parent)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return target


#: errors of ``fsync`` that mean "this file system does not sync", not "the data is lost"
_NO_SYNC = (errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EBADF, errno.EROFS)


def fsync_file(path) -> None:
    """Flush file ``path``'s data to the disk (``fsync``); an I/O error (``EIO``, ``ENOSPC``)
    raises, a file system that cannot sync is left as it is."""
    flags = os.O_RDWR if os.name == "nt" else os.O_RDONLY   # Windows syncs writable handles only
    fd = os.open(path, flags | getattr(os, "O_BINARY", 0))
    try:
        os.fsync(fd)
    except OSError as err:
        if err.errno not in _NO_SYNC:
            raise
    finally:
        os.close(fd)


def fsync_folder(path) -> None:
    """Make the entries of folder ``path`` (a rename into it) durable: ``fsync`` on the folder
    (POSIX; Windows has no folder sync and needs none for ``MoveFileEx``).  Never raises: the
    data was synced before the rename, which is then on disk at the latest at the next
    journal commit."""
    if os.name == "nt":
        return
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def replace_durably(src, dst) -> None:
    """``os.replace(src, dst)`` whose rename is on disk when it returns (the folder synced after
    it, as every atomic write here): for a file already written and synced under another name —
    a scene's pending segmentation renamed onto its final name."""
    fsync_file(src)
    os.replace(src, dst)
    fsync_folder(Path(dst).parent)


def fsync_tree(path) -> None:
    """:func:`fsync_file` every file under folder ``path`` and :func:`fsync_folder` each of its
    folders, deepest first (a mask folder or a zarr store before its rename)."""
    for folder, _, files in os.walk(path, topdown=False):
        for name in files:
            fsync_file(os.path.join(folder, name))
        fsync_folder(folder)


def _could_not_write(err: BaseException, target: Path, what: str) -> TagcastError:
    """The one line for a failed write of ``target`` (a "file" or "folder"): nothing was written."""
    reason = " ".join(str(err).split()) or type(err).__name__
    return TagcastError(f"could not write the {what} ({reason}); nothing was written"
                        + (f" and the existing {what} is unchanged" if target.exists() else ""),
                        path=target)


def atomic_write(path, write: Callable[[Path], None], *, force: bool = False) -> Path:
    """Call ``write(tmp_path)`` and move the result onto ``path`` atomically; return ``path``."""
    target = Path(path).expanduser()
    _check_file_target(target, force)
    remove_stale_temporaries(target.parent)
    tmp = _temp_path(target)
    try:
        write(tmp)
        fsync_file(tmp)              # the data on disk before the rename names it
        os.replace(tmp, target)
    except BaseException as err:
        try:
            tmp.unlink()
        except OSError:  # never created, or a read-only file system (EROFS): nothing to remove
            pass
        release_output(target)
        if not _write_failure(err):
            raise
        raise _could_not_write(err, target, "file") from err
    fsync_folder(target.parent)      # and the rename itself
    release_output(target)
    return target


def atomic_write_text(path, text: str, *, force: bool = False) -> Path:
    """Write UTF-8 text (``\\n`` line ends) atomically."""
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8", newline="\n"),
                        force=force)


def atomic_write_png(path, image, *, force: bool = False) -> Path:
    """Write an (H, W[, 3|4]) uint8 array as PNG atomically (row 0 is the top of the picture)."""
    from PIL import Image

    def write(tmp: Path) -> None:
        buf = io.BytesIO()
        Image.fromarray(image).save(buf, format="PNG")
        tmp.write_bytes(buf.getvalue())

    return atomic_write(path, write, force=force)
