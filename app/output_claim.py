"""One writer per output: a claim file beside the output, taken before the work starts.

Two runs writing the same output (``tagcast islands a.nii.gz -o out.nii.gz`` started twice, two
``convert -o X.ome.zarr``) would each finish and rename its result onto the target, the second
silently replacing the first.  :func:`claim_output` creates ``.tagcast-claim-NAME`` with
``O_EXCL`` holding the process id; a second process finds it, sees that its writer still runs
and is refused with a one-line error before doing any work.  A claim whose process is gone
(killed with SIGKILL) is taken over.  Claims are released when the write is done
(:func:`release_output`) and at exit; a process may claim the same output again (a
``--force`` rewrite in one run).
"""

from __future__ import annotations

import atexit
import errno
import os
from pathlib import Path

from tagcast.errors import TagcastError

CLAIM_PREFIX = ".tagcast-claim-"
_HELD: set[Path] = set()


def claim_path(target: Path) -> Path:
    """The claim file of ``target`` (beside it)."""
    return target.parent / f"{CLAIM_PREFIX}{target.name}"


def process_alive(pid: int) -> bool:
    """Whether process ``pid`` still runs (another user's process counts; 0, negative and
    out-of-range ids do not — ``os.kill(0, 0)`` would signal our own process group)."""
    if not 0 < pid < 2**31:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True      # another user's process
    return True


def _young(claim: Path, seconds: float = 60.0) -> bool:
    """A claim without a readable pid may be one being written this instant: kept a minute."""
    import time

    try:
        return time.time() - claim.lstat().st_mtime < seconds
    except OSError:
        return False


def _holder(claim: Path) -> int | None:
    try:
        text = claim.read_text(encoding="ascii", errors="replace").strip()
    except OSError:
        return None
    return int(text) if text.isdigit() and len(text) < 12 else None


def _create_with_pid(claim: Path) -> None:
    """Create ``claim`` holding this process's id, or FileExistsError.

    The id is written to a private file first and hard-linked onto the claim name (``link``
    fails when the name exists, like ``O_EXCL``), so a claim never exists without its id: a run
    killed between creating the claim and writing into it would otherwise leave an empty claim,
    which has to be trusted as "being written this instant" for a minute.  File systems without
    hard links fall back to ``O_EXCL`` and a write."""
    pid = str(os.getpid())
    private = claim.parent / f".tagcast-p{pid}-{os.urandom(4).hex()}-claim"  # a temporary's name
    try:
        fd = os.open(private, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    except OSError:
        private = None
    if private is not None:
        try:
            os.write(fd, pid.encode("ascii"))
            os.close(fd)
            try:
                os.link(private, claim)
                return
            except FileExistsError:
                raise
            except OSError as err:
                if err.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP, errno.EXDEV,
                                     errno.EMLINK):
                    raise
        finally:
            try:
                os.unlink(private)
            except OSError:
                pass
    fd = os.open(claim, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    with os.fdopen(fd, "w", encoding="ascii") as fh:
        fh.write(pid)


def claim_output(path) -> Path:
    """Claim ``path`` for this process; TagcastError when another live tagcast process holds it.

    Folders that cannot take the claim file (read-only) are left to the writability checks."""
    target = Path(os.path.expanduser(str(path)).rstrip("/" + os.sep) or "/")
    claim = claim_path(target)
    for _ in range(3):
        try:
            _create_with_pid(claim)
        except FileExistsError:
            pid = _holder(claim)
            if pid == os.getpid():
                _HELD.add(claim)
                return target
            if (pid is not None and process_alive(pid)) or (pid is None and _young(claim)):
                raise TagcastError(f"another tagcast process (pid {pid or '?'}) is writing this output "
                                   "right now; wait for it to finish or choose another name",
                                   path=target) from None
            try:   # its writer is gone (killed): take the claim over
                claim.unlink()
            except FileNotFoundError:
                pass
            except OSError:
                return target
            continue
        except OSError as err:
            if err.errno == errno.ENAMETOOLONG:
                raise TagcastError("the file name is too long for the file system; choose a "
                                   "shorter name", path=target) from None
            return target   # read-only or missing folder: the writability check says so
        _HELD.add(claim)
        return target
    raise TagcastError("another tagcast process keeps claiming this output; try again",
                       path=target)


def claimed_by_another(path) -> bool:
    """Whether another live tagcast process holds the claim on ``path`` (is writing it now)."""
    target = Path(os.path.expanduser(str(path)).rstrip("/" + os.sep) or "/")
    claim = claim_path(target)
    if not claim.exists():
        return False
    pid = _holder(claim)
    if pid is None:
        return _young(claim)
    return pid != os.getpid() and process_alive(pid)


def release_output(path) -> None:
    """Give up this process's claim on ``path`` (nothing when it holds none)."""
    target = Path(os.path.expanduser(str(path)).rstrip("/" + os.sep) or "/")
    claim = claim_path(target)
    if claim in _HELD:
        _HELD.discard(claim)
        if _holder(claim) == os.getpid():
            try:
                claim.unlink()
            except OSError:
                pass


@atexit.register
def release_all() -> None:
    """Remove every claim this process holds (at exit, and on the CLI's way out)."""
    for claim in list(_HELD):
        if _holder(claim) == os.getpid():
            try:
                claim.unlink()
            except OSError:
                pass
    _HELD.clear()


def remove_stale_claims(folder) -> list[Path]:
    """Remove the claim files in ``folder`` whose process is gone (a writer killed by SIGKILL)."""
    removed = []
    try:
        names = [n for n in os.listdir(folder) if n.startswith(CLAIM_PREFIX)]
    except OSError:
        return removed
    for name in names:
        claim = Path(folder) / name
        pid = _holder(claim)
        if (pid is None and not _young(claim)) or (pid is not None and pid != os.getpid()
                                                   and not process_alive(pid)):
            try:
                claim.unlink()
                removed.append(claim)
            except OSError:
                continue
    return removed
