"""Task threads per LocalCluster worker (``--threads-per-worker``, default dask's own rule).

One worker on a 2-core machine runs two block tasks at once (the kernels they call release the
GIL), so it uses the cores the in-memory engine's kernels use; several task threads need numba's
thread-safe threading layer, else one thread.  The report states each worker's threads."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("distributed")

import tagcast  # noqa: E402
from tagcast.dask_engine import ClusterOptions, worker_threads  # noqa: E402
from tagcast.errors import TagcastError  # noqa: E402


def test_default_threads_share_the_cores_out_as_dask_does(monkeypatch):
    import dask.system

    import tagcast.dask_engine as eng

    monkeypatch.setattr(eng, "_threadsafe_numba", lambda: True)
    monkeypatch.setattr(dask.system, "CPU_COUNT", 2)
    assert worker_threads(ClusterOptions(workers=1)) == 2
    assert worker_threads(ClusterOptions(workers=2)) == 1
    assert worker_threads(ClusterOptions(workers=3)) == 1
    monkeypatch.setattr(dask.system, "CPU_COUNT", 8)
    assert worker_threads(ClusterOptions(workers=3)) == 3  # ceil, as LocalCluster
    assert worker_threads(ClusterOptions(workers=1, threads_per_worker=1)) == 1
    with pytest.raises(TagcastError, match="--threads-per-worker"):
        worker_threads(ClusterOptions(workers=1, threads_per_worker=0))
    # numba without a thread-safe layer (workqueue aborts on concurrent launches): one thread
    monkeypatch.setattr(eng, "_threadsafe_numba", lambda: False)
    assert worker_threads(ClusterOptions(workers=1, threads_per_worker=4)) == 1


def _numba_layer():
    """In a worker: run a parallel kernel, then name the threading layer numba chose."""
    import numba

    from tagcast.segmentation import _kernels

    X = np.zeros((64, 1), np.float32)
    labels = np.zeros(64, np.uint8)
    _kernels.kmeans_assign(X, np.ones(64, np.bool_), np.zeros((2, 1)), labels)
    return numba.threading_layer(), numba.config.NUMBA_NUM_THREADS


@pytest.mark.slow
def test_a_two_thread_worker_runs_numba_thread_safe_and_says_so(tmp_path):
    from tagcast.dask_engine import _threadsafe_numba, dask_client, describe

    if not _threadsafe_numba():
        pytest.skip("numba has neither the OpenMP nor the TBB threading layer here")
    opts = ClusterOptions(workers=1, threads_per_worker=2, memory_limit="1GB")
    with dask_client(opts) as client:
        info = describe(client, opts)
        (layer, numba_threads), = client.run(_numba_layer).values()
    assert [w["threads"] for w in info["workers"]] == [2]
    assert layer in ("omp", "tbb") and numba_threads == 1


@pytest.mark.slow
def test_threads_per_worker_on_the_command_line_reaches_the_report(tmp_path):
    nib = pytest.importorskip("nibabel")
    from tests.cli.test_segment_dask import _env, _phantom, _params

    vol = tmp_path / "ph.nii.gz"
    nib.save(nib.Nifti1Image(_phantom(), np.eye(4)), str(vol))
    params = tmp_path / "p.json"
    params.write_text(_params().to_json())
    out, report = tmp_path / "seg.nii.gz", tmp_path / "r.json"
    r = subprocess.run([sys.executable, "-m", "tagcast", "segment", str(vol), "-o", str(out),
                        "--engine", "dask", "--workers", "1", "--threads-per-worker", "1",
                        "--chunks", "20", "--report", str(report), "--params", str(params)],
                       capture_output=True, text=True, timeout=600, env=_env())
    assert r.returncode == 0, r.stderr
    assert [w["threads"] for w in json.loads(report.read_text())["engine"]["workers"]] == [1]
    ref = tagcast.segment(tagcast.load_volume(vol), k=5, params=_params())
    np.testing.assert_array_equal(tagcast.load_labels(out).original(), ref.labels)
