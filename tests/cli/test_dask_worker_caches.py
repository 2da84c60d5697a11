"""The dask workers' numba caches, empty or damaged: a remote cluster's workers say that they
compile (each looks in its own cache, not this machine's: before, nothing was said for a
``--scheduler`` run, tens of seconds to minutes of silence after an install), and a worker
whose cache holds a damaged index compiles that kernel again instead of failing every task
that calls it (``UnpicklingError``), as the ``tagcast`` command itself does."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

pytest.importorskip("distributed")

from tagcast import dask_engine  # noqa: E402
from tagcast.cli.main import main  # noqa: E402
from tagcast.errors import TagcastError  # noqa: E402

from tests.cli.test_segment_cli import _nifti, _volume  # noqa: E402

TINY = ("from numba import njit\n\n\n@njit(cache=True)\ndef add(a, b):\n    return a + b\n\n\n"
        "def call():\n    return add(1, 2)\n")
WORKERS_LINE = "segment: the workers compile the segmentation's numba kernels first"


@pytest.fixture(scope="module")
def damaged_cache(tmp_path_factory):
    """A numba cache folder whose one entry (the tiny kernel's) has a damaged index file, and
    the folder of the tiny kernel's module."""
    root = tmp_path_factory.mktemp("numba_cache")
    (root / "mod").mkdir()
    (root / "mod" / "tiny_kernel.py").write_text(TINY)
    cache = root / "cache"
    cache.mkdir()
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(root / "mod"))
    done = subprocess.run([sys.executable, "-c", "import tagcast, tiny_kernel; tiny_kernel.call()"],
                          env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    index = list(cache.rglob("*.nbi"))
    assert len(index) == 1
    _damage(index[0])
    return cache, root / "mod", index[0]


def _damage(index):
    index.write_bytes(b"\xbe" + os.urandom(99))   # not a pickle any more


def test_a_damaged_index_counts_as_not_cached(damaged_cache):
    cache, mod, index = damaged_cache
    _damage(index)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(mod))
    code = ("from tagcast import _numba_cache\n"
            "print(_numba_cache.uncached([('tiny_kernel', 'add')]))")
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "['tiny_kernel.add']"   # it compiles: the line is said


@pytest.fixture(scope="module")
def cluster(damaged_cache):
    """A LocalCluster whose worker uses the damaged cache folder (a 'remote' cluster: its
    cache is not this process's), connected through the engine's own dask_client."""
    cache, mod, _ = damaged_cache
    mp = pytest.MonkeyPatch()
    mp.setenv("NUMBA_CACHE_DIR", str(cache))   # the workers inherit it; this process's numba
    mp.syspath_prepend(str(mod))                # has read its own folder already (a spawned
    opts = dask_engine.ClusterOptions(workers=1, threads_per_worker=1)  # worker: our sys.path)
    try:
        with dask_engine.dask_client(opts) as client:
            mp.delenv("NUMBA_CACHE_DIR")
            yield client
    finally:
        mp.undo()


def test_a_worker_with_a_damaged_cache_entry_compiles_it_again(cluster, damaged_cache):
    import tiny_kernel

    _damage(damaged_cache[2])
    assert cluster.submit(tiny_kernel.call, pure=False).result(timeout=120) == 3
    with open(damaged_cache[2], "rb") as f:   # the worker rewrote a sound index over it
        assert f.read(1) != b"\xbe"


def test_a_remote_clusters_workers_say_they_compile(cluster, tmp_path, capsys, monkeypatch):
    def stop(*args, **kwargs):
        raise TagcastError("stopped before the segmentation in this test")

    monkeypatch.setattr(dask_engine, "run_chunked", stop)
    src = _nifti(tmp_path / "vol.nii.gz", _volume())
    address = cluster.scheduler_info()["address"]
    assert main(["segment", str(src), "-o", str(tmp_path / "a.nii.gz"), "--engine", "dask",
                 "--scheduler", address]) == 2
    err = capsys.readouterr().err.splitlines()
    said = [line for line in err if "numba" in line]
    assert len(said) == 1 and said[0].startswith(
        WORKERS_LINE + " (5 of 5 not cached on 1 of 1 worker): this run takes up to a few "
        "minutes longer"), err
    assert err[-1] == "tagcast: error: stopped before the segmentation in this test"
    assert not (tmp_path / "a.nii.gz").exists()
