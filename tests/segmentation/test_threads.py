"""Two ``segment`` calls from two threads at once must not abort the process.

numba's ``workqueue`` threading layer aborts when two threads enter parallel kernels at the same
time; ``segmentation._kernels`` serialises them under that layer.  The check runs in a
subprocess forced onto the workqueue layer (an abort would otherwise take pytest down with it).
"""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from tests.waiting import HANG_S

REPO = Path(__file__).resolve().parents[2]

SCRIPT = textwrap.dedent("""
    import threading, numpy as np, numba
    from tagcast.segmentation import segment
    rng = np.random.default_rng(0)
    vol = rng.normal(0, 10, (48, 48, 48)).astype(np.float32)
    vol[10:30, 10:30, 10:30] += 100; vol[30:44, 5:20, 25:45] += 200
    img = vol[:, :, 20].copy()
    serial = [segment(vol, k=3).labels, segment(img, k=3).labels]
    out = [None] * 8
    def work(i):
        for j in range(4):
            out[2 * j + i] = segment(vol if i == 0 else img, k=3).labels
    ts = [threading.Thread(target=work, args=(i,)) for i in (0, 1)]
    [t.start() for t in ts]; [t.join() for t in ts]
    assert all(o is not None for o in out), "a thread failed"
    assert all(np.array_equal(out[2 * j], serial[0]) for j in range(4))
    assert all(np.array_equal(out[2 * j + 1], serial[1]) for j in range(4))
    print("layer", numba.threading_layer(), "ok")
""")


@pytest.mark.parametrize("layer", ["workqueue", "default"])
def test_two_threads_segment_at_once(layer):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    if layer != "default":
        env["NUMBA_THREADING_LAYER"] = layer
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                         timeout=HANG_S, cwd=REPO, env=env)
    assert out.returncode == 0, (out.returncode, out.stderr[-1500:])
    assert "ok" in out.stdout
    if layer != "default":
        assert f"layer {layer}" in out.stdout
