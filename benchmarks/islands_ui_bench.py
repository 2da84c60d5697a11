"""How long each islands operation the user can start keeps the UI thread, worst case, at N³.

The worst case for the connected-component labelling is one object whose bounding box is the
whole volume, broken into very many pieces ("noise": 25 % of the voxels, below the percolation
threshold, ~10⁵ pieces); "solid" is one big object plus 200 one-voxel specks.  Each operation
runs through the viewer's own functions on this thread (``background=False``: what happens
below ``islands.BACKGROUND_VOXELS``), one fresh scene per row; CPU seconds of this process
(the machine is shared: CPU time is the steadier figure) and wall seconds.  The rows at the
threshold are what the UI thread may take; the rows above it are why bigger volumes go to the
background.

    python3 -m benchmarks.islands_ui_bench                 # 99³ (under the threshold), 199³
    python3 -m benchmarks.islands_ui_bench --sizes 64 128
"""

from __future__ import annotations

import argparse
import time

import numpy as np

OPS = ("split", "keep_largest", "remove_small", "click_keep", "click_remove")


def scene(n: int, kind: str):
    from tagcast.model.labels import labels_from_array
    from tagcast.model.lut import LookupTable
    from tagcast.model.state import ViewerState
    from tagcast.model.volume import Volume
    from tagcast.viewer.actions import scene as scene_actions

    rng = np.random.default_rng(0)
    lab = np.zeros((n, n, n), np.uint8)
    if kind == "noise":
        lab[rng.random(lab.shape) < 0.25] = 1
    else:
        lab[2:-2, 2:-2, 2:-2] = 1
        idx = rng.integers(0, n, (200, 3))
        lab[0, idx[:, 1], idx[:, 2]] = 1
    st = ViewerState()
    lv = labels_from_array(lab, affine=np.eye(4), spacing=(1, 1, 1))
    vol = Volume(np.zeros(lab.shape, np.int16), (1.0, 1.0, 1.0), np.eye(4))
    scene_actions.load_scene(st, vol, lv, LookupTable.for_values(lv.values))
    return st


def run_op(st, op: str) -> tuple[float, float]:
    from tagcast.viewer.editor import islands
    from tagcast.viewer.editor import state as es

    ed = es.editor(st)
    ed.min_voxels = 100
    if op.startswith("click"):
        ed.island_click = op.split("_")[1]
        ijk = tuple(int(v) for v in np.argwhere(st.labels.ids == 1)[0])
        fn = lambda: islands.island_click(st, ijk, background=False)
    else:
        fn = lambda: islands.islands_op(st, op, 1, background=False)
    c0, w0 = time.process_time(), time.perf_counter()
    fn()
    return time.process_time() - c0, time.perf_counter() - w0


def main(argv=None) -> int:
    from tagcast.viewer.editor.islands import BACKGROUND_VOXELS

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[99, 199])
    args = ap.parse_args(argv)
    print(f"background threshold: {BACKGROUND_VOXELS:,} voxels")
    print(f"{'N³':>5} {'voxels':>11} {'case':6} " + " ".join(f"{op:>13}" for op in OPS)
          + "   (CPU s / wall s)")
    for n in args.sizes:
        for kind in ("noise", "solid"):
            cells = []
            for op in OPS:
                cpu, wall = run_op(scene(n, kind), op)
                cells.append(f"{cpu:6.2f}/{wall:5.2f}")
            where = "UI thread" if n ** 3 < BACKGROUND_VOXELS else "background"
            print(f"{n:5d} {n ** 3:11,d} {kind:6} " + " ".join(f"{c:>13}" for c in cells)
                  + f"   ({where})", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
