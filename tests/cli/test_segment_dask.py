"""``tagcast segment --engine dask`` on real dask.distributed processes (loopback only).

A scheduler and workers are started with dask's own ``dask scheduler`` / ``dask worker``
commands as subprocesses, and the CLI runs in a subprocess too, as a user would run it.  The
volumes are small (40³, 8 blocks) so each test takes seconds; nothing asserts a duration (only the
connect timeout is an argument).
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.waiting import HANG_S

pytest.importorskip("distributed")
pytest.importorskip("zarr")
nib = pytest.importorskip("nibabel")

import tagcast  # noqa: E402

# real processes (a scheduler, workers, the CLI): CI's main step runs them; its lower-bounds
# step (dask/distributed 2023.1) leaves them out with the other slow tests
pytestmark = pytest.mark.slow


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _phantom(n=40, seed=0):
    x, y, z = np.mgrid[:n, :n, :n]
    img = np.full((n, n, n), 100.0, np.float32)
    img[(x - 10) ** 2 + (y - 10) ** 2 + (z - 12) ** 2 < 6 ** 2] = 400
    img[(x - 30) ** 2 + (y - 30) ** 2 + (z - 28) ** 2 < 6 ** 2] = 400
    img[20:30, 5:15, 25:35] = 700
    img += np.random.default_rng(seed).normal(0, 20, img.shape).astype(np.float32)
    return img.astype(np.int16)


@pytest.fixture(scope="module")
def volume(tmp_path_factory):
    path = tmp_path_factory.mktemp("vol") / "ph.nii.gz"
    nib.save(nib.Nifti1Image(_phantom(), np.diag([1.0, 1.0, 1.0, 1.0])), str(path))
    return path


def _params():
    from tests.segmentation.test_dask_engine import engine_params

    return engine_params()


@pytest.fixture(scope="module")
def params_file(tmp_path_factory):
    """The parameter set both engines run (see test_dask_engine.engine_params)."""
    path = tmp_path_factory.mktemp("params") / "p.json"
    path.write_text(_params().to_json())
    return path


def _tagcast(*args, timeout=240, **kw):
    return subprocess.run([sys.executable, "-m", "tagcast", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, **kw)


def _env():
    return dict(os.environ, NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1")


def _start(cmd):
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=_env(), start_new_session=True)


def _wait_workers(address, n, timeout=60.0):
    from distributed import Client

    with Client(address, timeout=timeout) as c:
        c.wait_for_workers(n, timeout=timeout)


@pytest.fixture
def cluster():
    """``dask scheduler`` + two ``dask worker`` processes on 127.0.0.1; yields
    ``(address, [worker processes])``."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    sched = _start(dask + ["--host", "127.0.0.1", "--port", str(port), "--no-dashboard"])
    workers = [_start([sys.executable, "-m", "distributed.cli.dask_worker", address,
                       "--nthreads", "1", "--no-dashboard", "--no-nanny",
                       "--memory-limit", "1GB", "--host", "127.0.0.1"]) for _ in range(2)]
    try:
        _wait_workers(address, 2)
        yield address, workers
    finally:
        for p in workers + [sched]:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in workers + [sched]:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


def _leftovers(folder: Path):
    return [p.name for p in folder.iterdir() if p.name.startswith(".tagcast-p") or ".partial-" in p.name
            or ".scratch-" in p.name]


def test_segment_through_a_scheduler_matches_memory(cluster, volume, params_file, tmp_path):
    address, _ = cluster
    out, report = tmp_path / "seg.ome.zarr", tmp_path / "seg.json"
    r = _tagcast("segment", volume, "-o", out, "--engine", "dask", "--scheduler", address,
                 "--chunks", "20", "--report", report, "--params", params_file)
    assert r.returncode == 0, r.stderr
    assert "segment: kmeans done" in r.stderr and "segment: objects done" in r.stderr
    rep = json.loads(report.read_text())
    assert rep["engine"]["name"] == "dask" and rep["engine"]["scheduler"] == address
    assert len(rep["engine"]["workers"]) == 2 and rep["engine"]["blocks"] == 8
    got = tagcast.load_labels(out)
    ref = tagcast.segment(tagcast.load_volume(volume), k=5, params=_params())
    assert rep["report"]["split_created"] == ref.report.split_created
    np.testing.assert_array_equal(got.original(), ref.labels)
    assert _leftovers(tmp_path) == []


def test_a_worker_killed_mid_run_never_leaves_half_an_output(cluster, volume, params_file,
                                                            tmp_path):
    address, workers = cluster
    out = tmp_path / "seg.ome.zarr"
    proc = subprocess.Popen([sys.executable, "-m", "tagcast", "segment", str(volume), "-o",
                             str(out), "--engine", "dask", "--scheduler", address, "--chunks",
                             "20", "--params", str(params_file)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    for line in proc.stderr:  # one line per finished phase (not a terminal)
        lines.append(line)
        if "preprocess done" in line:
            os.killpg(workers[0].pid, signal.SIGKILL)
            break
    _, rest = proc.communicate(timeout=240)
    err = "".join(lines) + rest
    if proc.returncode == 0:  # dask moved the lost tasks to the other worker
        ref = tagcast.segment(tagcast.load_volume(volume), k=5, params=_params())
        np.testing.assert_array_equal(tagcast.load_labels(out).original(), ref.labels)
    else:
        assert proc.returncode == 2
        assert [ln for ln in err.splitlines() if ln.startswith("tagcast: error:")]
        assert "Traceback" not in err
        assert not out.exists()
    assert _leftovers(tmp_path) == []


def test_every_worker_killed_mid_run_is_one_clean_error(cluster, volume, params_file,
                                                        tmp_path):
    # both workers die after the first phase: the scheduler would keep the tasks queued for
    # workers that never come; the engine gives up after tagcast.no-workers-timeout (3 s
    # here) with one line, exit 2, and leaves neither the output nor its scratch
    from tests.waiting import HANG_S

    address, workers = cluster
    out = tmp_path / "seg.ome.zarr"
    env = dict(_env(), DASK_TAGCAST__NO_WORKERS_TIMEOUT="3")
    proc = subprocess.Popen([sys.executable, "-m", "tagcast", "segment", str(volume), "-o",
                             str(out), "--engine", "dask", "--scheduler", address, "--chunks",
                             "20", "--params", str(params_file)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    lines = []
    for line in proc.stderr:
        lines.append(line)
        if "preprocess done" in line:
            for w in workers:
                os.killpg(w.pid, signal.SIGKILL)
            break
    _, rest = proc.communicate(timeout=HANG_S)
    err = ("".join(lines) + rest).splitlines()
    assert proc.returncode == 2, err
    errors = [ln for ln in err if ln.startswith("tagcast: error:")]
    assert len(errors) == 1 and "lost its workers" in errors[0] and "nothing was written" in \
        errors[0]
    assert not [ln for ln in err if "Traceback" in ln]
    assert not out.exists() and _leftovers(tmp_path) == []


def test_a_task_that_kills_its_worker_fails_after_the_allowed_retries(tmp_path):
    # a task that takes its worker down every time (the out-of-memory case) is retried by
    # dask on restarted workers, allowed-failures + 1 attempts in all, then fails as
    # KilledWorker, which the engine turns into one line
    import dask
    from distributed import Client, LocalCluster

    from tagcast.dask_engine import _failure
    from tagcast.segmentation.chunked._blocks import run_tasks

    attempts = tmp_path / "attempts.txt"

    def crash(path):
        with open(path, "a") as f:
            f.write("x\n")
        os._exit(1)

    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                          dashboard_address=None, host="127.0.0.1", silence_logs=50) as lc, \
                Client(lc, set_as_default=True) as client:
            with pytest.raises(Exception) as info:
                run_tasks([dask.delayed(crash, pure=False)(str(attempts))])
            # the nanny restarts the killed worker; closing the cluster before that process has
            # started fails inside distributed ("can only join a started process", seen once in
            # a CI run on a loaded machine): wait for it (a hang guard, not a timing)
            client.wait_for_workers(1, timeout=HANG_S)
    assert type(info.value).__name__ == "KilledWorker"
    assert attempts.read_text().count("x") == 2  # allowed-failures (1) + 1
    msg = str(_failure(info.value))
    assert "\n" not in msg and "nothing was written" in msg and "--memory-limit" in msg


def test_unreachable_scheduler_is_one_clean_line(volume, tmp_path):
    out = tmp_path / "seg.ome.zarr"
    r = _tagcast("segment", volume, "-o", out, "--engine", "dask", "--scheduler",
                 f"tcp://127.0.0.1:{_free_port()}", "--connect-timeout", "2", timeout=60)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tagcast: error: cannot reach the dask "
                                                   "scheduler at tcp://127.0.0.1:")
    assert not out.exists() and _leftovers(tmp_path) == []


def test_local_cluster_writes_nifti(volume, params_file, tmp_path):
    out, report = tmp_path / "seg.nii.gz", tmp_path / "r.json"
    r = _tagcast("segment", volume, "-o", out, "--engine", "dask", "--workers", "1",
                 "--memory-limit", "1GB", "--chunks", "20", "--report", report, "--params",
                 params_file, env=_env())
    assert r.returncode == 0, r.stderr
    ref = tagcast.segment(tagcast.load_volume(volume), k=5, params=_params())
    np.testing.assert_array_equal(tagcast.load_labels(out).original(), ref.labels)
    eng = json.loads(report.read_text())["engine"]
    assert eng["scheduler"] == "LocalCluster" and eng["memory_limit"] == "1GB"
    assert eng["fisher_order"] == "raster"


def test_bad_options_fail_before_any_work(volume, tmp_path):
    r = _tagcast("segment", volume, "-o", tmp_path / "x.ome.zarr", "--engine", "dask",
                 "--chunks", "8")
    assert r.returncode == 2 and "--chunks" in r.stderr
    r = _tagcast("segment", volume, "-o", tmp_path / "x.ome.zarr", "--engine", "dask",
                 "--memory-limit", "lots")
    assert r.returncode == 2 and "--memory-limit" in r.stderr
    params = tmp_path / "p.json"
    params.write_text(json.dumps({"edges": True}))
    r = _tagcast("segment", volume, "-o", tmp_path / "x.ome.zarr", "--engine", "dask",
                 "--params", params, "--workers", "1", env=_env())
    assert r.returncode == 2 and "SegmentParams.edges" in r.stderr
    assert not (tmp_path / "x.ome.zarr").exists() and _leftovers(tmp_path) == []


def test_python_api_engine_dask(volume, tmp_path):
    vol = tagcast.load_volume(volume)
    res = tagcast.segment(vol, engine="dask", workers=1, memory_limit="1GB", chunks=20,
                          output=tmp_path / "api.ome.zarr", params=_params())
    ref = tagcast.segment(vol, k=5, params=_params())
    np.testing.assert_array_equal(res.labels, ref.labels)
    assert res.engine["name"] == "dask" and res.engine["blocks"] == 8
    np.testing.assert_array_equal(tagcast.load_labels(tmp_path / "api.ome.zarr").original(),
                                  ref.labels)
    with pytest.raises(tagcast.TagcastError, match="engine"):
        tagcast.segment(vol, engine="spark")
