"""The dask engine's last step, the OME-Zarr label pyramid, on a real cluster whose workers die.

The pyramid is computed on the cluster (``write_label_zarr``); when every worker is gone the
scheduler keeps its tasks queued for workers that may still join, so a plain ``dask.compute``
would wait for ever.  The write waits as the segmentation's phases do: after
``tagcast.no-workers-timeout`` seconds without a worker it stops with one line, and the
temporary store is removed, so no half-written output is left.  A real ``dask scheduler`` and
two ``dask worker`` processes (the fixture of test_segment_dask.py); nothing asserts a duration.
"""

from __future__ import annotations

import os
import signal
import threading
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("distributed")
pytest.importorskip("zarr")

from tests.cli.test_segment_dask import cluster  # noqa: E402,F401 - the real-cluster fixture
from tests.waiting import HANG_S  # noqa: E402

pytestmark = pytest.mark.slow


def _label_store(folder: Path):
    """A 40³ uint8 label store of 20³ chunks (the segmentation's own Store), two objects."""
    from tagcast.segmentation.chunked._blocks import Grid, Store

    grid = Grid((40, 40, 40), (20, 20, 20))
    store = Store(folder / "labels.zarr", grid, np.uint8)
    labels = np.zeros(grid.shape, np.uint8)
    labels[5:15, 5:15, 5:15] = 1
    labels[22:35, 10:30, 18:25] = 2
    for _, region in grid.blocks():
        store.write(region, labels[region])
    return store, labels


class _KillWorkers:
    """A ``progress`` context for ``write_label_zarr`` that kills every worker on entry: after
    the label histogram was computed on them and the temporary store was created, before the
    pyramid's tasks are sent — the workers die during the write."""

    def __init__(self, workers):
        self.workers = workers

    def __call__(self):
        return self

    def __enter__(self):
        for w in self.workers:
            os.killpg(w.pid, signal.SIGKILL)
        for w in self.workers:
            w.wait(timeout=HANG_S)
        return self

    def __exit__(self, *exc):
        return False


def _leftovers(folder: Path):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(".tagcast-p"))


def test_workers_dying_in_the_output_write_is_one_line_and_no_output(cluster, tmp_path):
    import dask
    from distributed import Client

    from tagcast.dask_engine import write_outputs
    from tagcast.errors import TagcastError

    address, workers = cluster
    store, _ = _label_store(tmp_path)
    out = tmp_path / "seg.ome.zarr"
    result = SimpleNamespace(labels=store)
    volume = SimpleNamespace(affine=np.eye(4), spacing=(1.0, 1.0, 1.0))
    outcome = {}

    def write():
        try:
            write_outputs(result, out, str(out), kind="ome-zarr", volume=volume, force=False,
                          progress=_KillWorkers(workers))
            outcome["ok"] = True
        except BaseException as err:  # noqa: BLE001 - the test looks at what came out
            outcome["error"] = err

    with dask.config.set({"tagcast.no-workers-timeout": 3}), \
            Client(address, timeout=30, set_as_default=True):
        thread = threading.Thread(target=write, daemon=True)
        thread.start()
        thread.join(HANG_S)  # a hang guard: without the watch the write waits for ever
        assert not thread.is_alive(), "the output write waited for workers that never came"
    err = outcome.get("error")
    assert isinstance(err, TagcastError), outcome
    msg = str(err)
    assert "\n" not in msg
    assert "lost its workers while writing the output" in msg and "nothing was written" in msg
    assert not out.exists() and _leftovers(tmp_path) == []


def test_the_output_write_on_a_real_cluster_reads_back(cluster, tmp_path):
    # the same path with the workers alive: the pyramid's level 0 holds the labels
    from distributed import Client

    import tagcast
    from tagcast.dask_engine import write_outputs

    address, _ = cluster
    store, labels = _label_store(tmp_path)
    out = tmp_path / "seg.ome.zarr"
    with Client(address, timeout=30, set_as_default=True):
        write_outputs(SimpleNamespace(labels=store), out, str(out), kind="ome-zarr",
                      volume=SimpleNamespace(affine=np.eye(4), spacing=(1.0, 1.0, 1.0)),
                      force=False)
    np.testing.assert_array_equal(tagcast.load_labels(out).original(), labels)
    assert _leftovers(tmp_path) == []
