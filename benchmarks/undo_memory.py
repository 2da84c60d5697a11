"""RSS kept by the undo history of label replacements (issue 14), bounded vs unbounded.

``python3 -m benchmarks.undo_memory [--size 96] [--steps 200]`` replaces the labels of an N³
scene ``--steps`` times, then undoes everything, then opens a new scene, and prints one JSON line
per run: the RSS growth after each stage, with the default byte bound and with no bound, side
by side (same process start, same arrays).  Each run is its own subprocess, so one run's freed
heap does not hide the other's.
"""

from __future__ import annotations

import argparse
import subprocess
import sys

RUN = r"""
import gc, json, os, sys
import numpy as np
from tagcast.model.labels import labels_from_array
from tagcast.model.state import History, ViewerState
from tagcast.model.volume import Volume
from tagcast.viewer.actions import scene as scene_actions
from tagcast.viewer.actions import undo as undo_actions

def rss_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20

n, steps, bounded = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3] == "1"
aff = np.eye(4)
vol = Volume(np.zeros((n, n, n), np.float32), (1, 1, 1), aff)
st = ViewerState()
if not bounded:
    st.history = History(limit=10**9, max_bytes=2**60)
base = np.random.default_rng(0).integers(0, 5, (n, n, n)).astype(np.uint8)
scene_actions.load_scene(st, vol, labels_from_array(base, affine=aff, spacing=(1, 1, 1)))
gc.collect(); r0 = rss_mb()
for i in range(steps):
    new = np.where(base == 4, 5 + i % 250, base).astype(np.uint8)
    scene_actions.replace_labels(st, labels_from_array(new, affine=aff, spacing=(1, 1, 1)))
gc.collect(); r1 = rss_mb()
kept = len(st.history.undo_stack)
while undo_actions.undo(st):
    pass
gc.collect(); r2 = rss_mb()
scene_actions.load_scene(st, vol, labels_from_array(base, affine=aff, spacing=(1, 1, 1)))
gc.collect(); r3 = rss_mb()
print(json.dumps({"history": f"{st.history.max_bytes / 2**20:.0f} MB" if bounded else "unbounded",
                  "size": n, "steps": steps, "steps_kept": kept,
                  "rss_mb_after_steps": round(r1 - r0), "rss_mb_after_undo_all": round(r2 - r0),
                  "rss_mb_after_new_scene": round(r3 - r0)}))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=96)
    ap.add_argument("--steps", type=int, default=200)
    args = ap.parse_args(argv)
    for bounded in ("1", "0"):
        out = subprocess.run([sys.executable, "-c", RUN, str(args.size), str(args.steps), bounded],
                             capture_output=True, text=True, check=True)
        sys.stdout.write(out.stdout)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
