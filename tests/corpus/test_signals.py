"""Kills and concurrent runs (issue 23's corpus, the cases that need real processes).

SIGINT and SIGTERM during ``convert`` and during a mask-folder write: one ``tagcast: error:``
line, exit 130 / 143 (the shell's convention for an interrupted run), no output and no temporary
left.  SIGKILL cannot be answered: what it leaves is removed by the next write into the folder.
Two processes writing one output: the second is refused while the first holds its claim; a dead
holder's claim is taken over.  Two processes sharing the pyramid cache both succeed with the
same result.  The signal is sent once the writer's temporary exists, so it lands mid-write.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import nibabel as nib
import numpy as np
import pytest
from tests.waiting import HANG_S

REPO = Path(__file__).resolve().parents[2]
OUTCOMES: list[tuple[str, str]] = []


def _env():
    env = {k: v for k, v in os.environ.items() if k != "TAGCAST_DEBUG"}
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _default_sigint():
    # a test runner started in the background without job control (``cmd &`` in a script)
    # runs with SIGINT ignored, and Python then keeps it ignored in its children: the
    # writer must get SIGINT as a user's Ctrl+C gives it
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(*args, cwd):
    return subprocess.Popen([sys.executable, "-m", "tagcast", *map(str, args)], cwd=cwd,
                            env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint)


def _temporaries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def _wait_for_temporary(proc, folder: Path, timeout=HANG_S) -> bool:
    """True once the writer's ``.tagcast-p<pid>-`` temporary folder exists (False: it ended
    first).  Only a folder counts: the checks before the work make short-lived files of that
    name (the writability probe, the claim's private file), and a signal then would land
    before the write, not in it."""
    mark = f".tagcast-p{proc.pid}-"
    end = time.monotonic() + timeout
    while time.monotonic() < end and proc.poll() is None:
        if any(n.startswith(mark) and (folder / n).is_dir() for n in os.listdir(folder)):
            return True
        time.sleep(0.01)
    return False


@pytest.fixture(scope="module")
def big(tmp_path_factory):
    """A volume that takes a few seconds to convert, and labels of many objects (a long
    mask-folder write)."""
    d = tmp_path_factory.mktemp("signals")
    rng = np.random.default_rng(3)
    vol = rng.integers(0, 3000, size=(192, 192, 160)).astype(np.int16)
    nib.save(nib.Nifti1Image(vol, np.eye(4)), str(d / "vol.nii"))
    lab = np.zeros((96, 96, 96), np.uint8)
    for i in range(120):
        x, y, z = rng.integers(0, 88, 3)
        lab[x:x + 8, y:y + 8, z:z + 8] = i + 1
    nib.save(nib.Nifti1Image(lab, np.eye(4)), str(d / "lab.nii.gz"))
    img = rng.integers(0, 100, size=lab.shape).astype(np.int16)
    nib.save(nib.Nifti1Image(img, np.eye(4)), str(d / "img.nii.gz"))
    return d


def _interrupt(big, tmp_path, how: str, command: str):
    work = tmp_path / "w"
    work.mkdir()
    if command == "convert":
        out = work / "out.ome.zarr"
        proc = _start("convert", big / "vol.nii", "-o", out, "--chunks", "16", cwd=work)
    else:
        out = work / "masks"
        proc = _start("relabel", big / "lab.nii.gz", "-o", f"{out}/", "--map", "1:1", cwd=work)
    landed = _wait_for_temporary(proc, work)
    if not landed:
        proc.communicate(timeout=HANG_S)
        pytest.skip(f"{command} finished before the temporary was seen (machine too fast)")
    proc.send_signal({"SIGINT": signal.SIGINT, "SIGTERM": signal.SIGTERM,
                      "SIGKILL": signal.SIGKILL}[how])
    _, err = proc.communicate(timeout=HANG_S)
    return proc.returncode, err, out, work


@pytest.mark.parametrize("command", ["convert", "mask-folder"])
@pytest.mark.parametrize("how,status", [("SIGINT", 130), ("SIGTERM", 143)])
def test_an_interrupted_write_says_so_and_leaves_nothing(big, tmp_path, command, how, status):
    rc, err, out, work = _interrupt(big, tmp_path, how, command)
    errors = [line for line in err.splitlines() if line.startswith("tagcast: error: ")]
    ok = (rc == status and len(errors) == 1 and "no output was written" in errors[0]
          and "Traceback" not in err and not out.exists() and not _temporaries(work))
    OUTCOMES.append((f"{how} during {command}", "clean" if ok else f"rc {rc}: {err[-300:]}"))
    assert rc == status, err
    assert len(errors) == 1 and "no output was written" in errors[0], err
    assert "Traceback" not in err
    assert not out.exists() and not _temporaries(work)


@pytest.mark.parametrize("command", ["convert", "mask-folder"])
def test_what_sigkill_leaves_is_removed_by_the_next_write(big, tmp_path, command):
    rc, err, out, work = _interrupt(big, tmp_path, "SIGKILL", command)
    assert rc == -signal.SIGKILL
    assert not out.exists()
    left = _temporaries(work)
    assert left      # the temporary (and the claim) of the killed writer
    again = _start("islands", big / "lab.nii.gz", "-o", work / "later.nii.gz", cwd=work)
    _, err2 = again.communicate(timeout=HANG_S)
    assert again.returncode == 0, err2
    after = _temporaries(work)
    OUTCOMES.append((f"SIGKILL during {command}, then a later write",
                     "clean" if not after else f"left {after}"))
    assert after == [], after


def test_a_second_writer_of_one_output_is_refused_while_the_first_holds_it(big, tmp_path):
    out = tmp_path / "o.nii.gz"
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from tagcast.output_claim import "
         "claim_output; claim_output(sys.argv[1]); print('held', flush=True); time.sleep(600)",
         str(out)], env=_env(), stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        second = _start("islands", big / "lab.nii.gz", "-o", out, cwd=tmp_path)
        _, err = second.communicate(timeout=HANG_S)
        lines = err.strip().splitlines()
        ok = second.returncode == 2 and len(lines) == 1 and f"pid {holder.pid}" in lines[0]
        OUTCOMES.append(("a second writer while the first holds the output",
                         "clean" if ok else f"rc {second.returncode}: {err[-200:]}"))
        assert second.returncode == 2 and len(lines) == 1, err
        assert lines[0].startswith("tagcast: error: ") and f"pid {holder.pid}" in lines[0]
        assert not out.exists()
    finally:
        holder.kill()
        holder.wait()
    third = _start("islands", big / "lab.nii.gz", "-o", out, cwd=tmp_path)   # holder is gone
    _, err = third.communicate(timeout=HANG_S)
    assert third.returncode == 0, err
    assert out.exists() and _temporaries(tmp_path) == []


def test_two_converts_to_one_output_never_both_replace_it(big, tmp_path):
    out = tmp_path / "same.ome.zarr"
    procs = [_start("convert", big / "img.nii.gz", "-o", out, "--chunks", "32", cwd=tmp_path)
             for _ in range(2)]
    results = [(p.wait(timeout=HANG_S), p.stderr.read()) for p in procs]
    codes = sorted(rc for rc, _ in results)
    for rc, err in results:
        if rc == 2:
            assert "another tagcast process" in err or "already exists" in err, err
        else:
            assert rc == 0, err
    OUTCOMES.append(("two converts to one output", f"exit codes {codes}"))
    # no --force: the later one is refused, by the claim while the first writes or because
    # OUT exists once it is done — never two runs that each replace the output
    assert codes == [0, 2], results
    from tagcast.io import load_volume

    assert load_volume(out).data.shape == (96, 96, 96)
    assert _temporaries(tmp_path) == []


def test_two_processes_sharing_the_pyramid_cache_agree(big, tmp_path):
    cache = tmp_path / "cache"
    lab = tmp_path / "lab16.nii"
    data = np.asarray(nib.load(str(big / "lab.nii.gz")).dataobj).astype(np.uint16) * 3
    nib.save(nib.Nifti1Image(data, np.eye(4)), str(lab))
    os.utime(lab, (1e9, 1e9))
    env = dict(_env(), TAGCAST_PYRAMID_CACHE=str(cache))
    outs = [tmp_path / f"r{i}.nii.gz" for i in range(2)]
    procs = [subprocess.Popen([sys.executable, "-m", "tagcast", "relabel", str(lab), "-o", str(o),
                               "--map", "3:1"], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for o in outs]
    for p in procs:
        _, err = p.communicate(timeout=HANG_S)
        assert p.returncode == 0, err
    a, b = (np.asarray(nib.load(str(o)).dataobj) for o in outs)
    expect = data.astype(np.int64)
    expect[expect == 3] = 1
    np.testing.assert_array_equal(a, expect)
    np.testing.assert_array_equal(b, expect)
    OUTCOMES.append(("two processes sharing the pyramid cache", "clean"))


def test_zz_print_the_outcomes(capsys):
    with capsys.disabled():
        print(f"\nsignal/concurrency corpus: {len(OUTCOMES)} cases")
        for name, outcome in OUTCOMES:
            print(f"  {name}: {outcome}")
