"""The one atomic writer: read-only file systems, killed writers and their stale temporaries,
and the up-front output check (issue 14)."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import shutil
import textwrap
import time
from pathlib import Path

import pytest

from tests.waiting import HANG_S

from tagcast.errors import TagcastError
from tagcast.progress import Cancelled
from tagcast import atomic
from tagcast.atomic import atomic_write, atomic_write_text, check_writable, remove_stale_temporaries

REPO = Path(__file__).resolve().parents[2]


def _temporaries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(".tagcast-"))


def test_a_read_only_file_system_is_a_clean_error_and_leaves_nothing(tmp_path, monkeypatch):
    """EROFS from the write *and* from the clean-up's unlink escaped as OSError (atomic.py:36)."""
    def write(tmp: Path) -> None:
        raise OSError(errno.EROFS, "Read-only file system", str(tmp))

    real_unlink = Path.unlink

    def unlink(self, *a, **kw):
        if self.name.startswith(".tagcast-"):
            raise OSError(errno.EROFS, "Read-only file system", str(self))
        return real_unlink(self, *a, **kw)

    monkeypatch.setattr(Path, "unlink", unlink)
    with pytest.raises(TagcastError, match="Read-only file system.*nothing was written"):
        atomic_write(tmp_path / "out.txt", write)
    assert not (tmp_path / "out.txt").exists()


def test_check_writable_names_a_read_only_file_system(tmp_path, monkeypatch):
    def refuse(path, flags, mode=0o777):
        raise OSError(errno.EROFS, "Read-only file system", path)

    monkeypatch.setattr(atomic.os, "open", refuse)
    with pytest.raises(TagcastError, match="read-only.*choose another folder"):
        check_writable(tmp_path / "labels.nii.gz")


def test_check_writable_refuses_what_atomic_write_would_refuse(tmp_path):
    (tmp_path / "old.png").write_bytes(b"x")
    with pytest.raises(TagcastError, match="does not exist"):
        check_writable(tmp_path / "missing" / "a.png")
    with pytest.raises(TagcastError, match="is a folder"):
        check_writable(tmp_path, force=True)
    with pytest.raises(TagcastError, match=r"already exists \(the --report file\)"):
        check_writable(tmp_path / "old.png", what="the --report file")
    assert check_writable(tmp_path / "old.png", force=True) == tmp_path / "old.png"
    # the probe file is gone; the output is claimed until written (tagcast.output_claim)
    assert _temporaries(tmp_path) == [".tagcast-claim-old.png"]
    from tagcast.output_claim import release_output

    release_output(tmp_path / "old.png")
    assert _temporaries(tmp_path) == []


def test_stale_temporaries_of_dead_writers_are_removed_on_the_next_write(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    pid = int(dead.stdout)
    stale = tmp_path / f".tagcast-p{pid}-0badc0de-labels.nii.gz"
    mine = tmp_path / f".tagcast-p{os.getpid()}-12345678-other.png"      # a live writer's
    legacy_old = tmp_path / ".tagcast-deadbeef-old.json"                  # before pids: by age
    legacy_new = tmp_path / ".tagcast-cafef00d-new.json"
    unrelated = tmp_path / ".tagcast-notes"
    for p in (stale, mine, legacy_old, legacy_new, unrelated):
        p.write_bytes(b"partial")
    hour_ago = time.time() - 2 * 3600
    os.utime(legacy_old, (hour_ago, hour_ago))
    atomic_write_text(tmp_path / "report.json", "{}")
    assert _temporaries(tmp_path) == sorted([mine.name, legacy_new.name, unrelated.name])
    day_later = time.time() + atomic.STALE_AGE_S + 60
    assert set(remove_stale_temporaries(tmp_path, now=day_later)) == {mine, legacy_new}  # by age
    assert _temporaries(tmp_path) == [unrelated.name]  # not our naming: never touched


def test_a_temporary_naming_process_0_is_stale_not_our_process_group(tmp_path):
    # os.kill(0, 0) signals our own process group and succeeds: pid 0 must not read as alive
    from tagcast.output_claim import process_alive

    assert process_alive(os.getpid()) and not process_alive(0) and not process_alive(2**40)
    zero = tmp_path / ".tagcast-p0-0badc0de-labels.nii.gz"
    zero.write_bytes(b"partial")
    assert remove_stale_temporaries(tmp_path) == [zero] and not zero.exists()


def test_a_writer_killed_mid_write_leaves_nothing_after_the_next_write(tmp_path):
    """SIGKILL during the write left `.tagcast-<hex>-NAME` in 8 of 16 tries, never removed."""
    script = textwrap.dedent(f"""
        import sys, time
        sys.path.insert(0, {str(REPO)!r})
        from tagcast.atomic import atomic_write
        def write(tmp):
            tmp.write_bytes(b"half a file")
            print("writing", flush=True)
            time.sleep(60)
        atomic_write({str(tmp_path / 'big.nii.gz')!r}, write)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "writing"
        assert len(_temporaries(tmp_path)) == 1
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert not (tmp_path / "big.nii.gz").exists()
    atomic_write_text(tmp_path / "next.txt", "ok")
    assert _temporaries(tmp_path) == []
    assert (tmp_path / "next.txt").read_text() == "ok"


@pytest.mark.parametrize("error", [Cancelled(), RuntimeError("a bug in the writer")])
def test_a_cancel_or_a_bug_during_the_write_propagates_and_leaves_the_old_file(tmp_path, error):
    """Only a failure to write (OSError, the writer's TagcastError) becomes "could not write";
    a Cancel from the progress hook (or a bug) propagates as it is, after the clean-up."""
    target = tmp_path / "out.txt"
    target.write_text("old")

    def write(tmp: Path) -> None:
        tmp.write_text("half")
        raise error

    with pytest.raises(type(error)):
        atomic_write(target, write, force=True)
    assert target.read_text() == "old" and _temporaries(tmp_path) == []


def test_a_cancel_while_writing_a_folder_propagates_and_leaves_the_old_masks(tmp_path):
    target = tmp_path / "masks"
    target.mkdir()
    (target / "liver.nii.gz").write_bytes(b"old")

    def write(tmp: Path) -> None:
        (tmp / "liver.nii.gz").write_bytes(b"half")
        raise Cancelled()

    with pytest.raises(Cancelled):
        atomic.atomic_write_folder(target, write, force=True)
    assert [p.name for p in target.iterdir()] == ["liver.nii.gz"]
    assert (target / "liver.nii.gz").read_bytes() == b"old" and _temporaries(tmp_path) == []


def test_a_disk_full_error_is_still_one_line_saying_nothing_was_written(tmp_path):
    def write(tmp: Path) -> None:
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp))

    with pytest.raises(TagcastError, match="could not write the file .*No space left.*nothing was written"):
        atomic_write(tmp_path / "out.txt", write)
    assert not (tmp_path / "out.txt").exists() and _temporaries(tmp_path) == []


def test_an_interrupted_write_leaves_no_temporary_even_if_a_thread_writes_on(tmp_path):
    """A worker thread of an interrupted write (dask's, writing zarr chunks) may recreate a
    folder inside the temporary after the writer removed it; the command's last step removes
    it again once the thread stops."""
    import threading

    from tagcast.atomic import _temp_path, remove_own_temporaries

    tmp = _temp_path(tmp_path / "out.ome.zarr")
    stop = threading.Event()

    def chunk_writer():            # keeps writing chunks for a while after the interrupt
        for i in range(20):
            (tmp / "0" / str(i)).mkdir(parents=True, exist_ok=True)
            time.sleep(0.01)
        stop.set()

    tmp.mkdir()
    writer = threading.Thread(target=chunk_writer)
    writer.start()
    shutil.rmtree(tmp, ignore_errors=True)          # the writer's own clean-up, too early
    # the bound is only a hang guard: it returns as soon as the folder stays gone
    assert remove_own_temporaries(settle_s=HANG_S) == []
    writer.join()
    remove_own_temporaries(settle_s=0.0)            # what runs at exit, after the threads
    assert stop.is_set() and not tmp.exists()


def test_a_claim_never_exists_without_its_process_id(tmp_path, monkeypatch):
    """The claim is linked into place already holding the pid: a run killed while claiming leaves
    no claim (or a whole one) — never an empty claim, which would block the output for a minute."""
    import tagcast.output_claim as oc

    target = tmp_path / "masks"

    def killed(*_args):
        raise KeyboardInterrupt   # stands in for a kill between writing the id and linking

    monkeypatch.setattr(oc.os, "link", killed)
    with pytest.raises(KeyboardInterrupt):
        oc.claim_output(target)
    assert not oc.claim_path(target).exists()
    monkeypatch.undo()
    oc.claim_output(target)
    try:
        assert oc.claim_path(target).read_text() == str(os.getpid())
        assert _temporaries(tmp_path) == [".tagcast-claim-masks"]   # the private file is gone
    finally:
        oc.release_output(target)
    assert _temporaries(tmp_path) == []
