"""Speed and memory of the segmentation pipeline next to scikit-learn KMeans, same run.

For each size (3D phantoms 128³ and 256³, 2D phantoms 512² and 2048²) it runs, on the same
intensities:

* ``segmentation.segment(img, k=5)`` with the default parameters (numba JIT warmed first: the
  kernels are cached on disk, so this is the cost a user sees from the second run on);
* ``sklearn.cluster.KMeans(n_clusters=5, n_init=1, algorithm="lloyd")`` to convergence;

and prints per-phase seconds, wall and CPU time for both, and the wall ratio.  Peak memory of
``segment`` is measured in a fresh subprocess (so earlier allocations do not hide it): the
tracemalloc peak (numpy reports its buffers to tracemalloc) and the growth of the peak RSS, each
in bytes per voxel.

    python3 -m benchmarks.segment_bench            # 128³, 256³, 512², 2048²
    python3 -m benchmarks.segment_bench --quick    # 32³ and 128², seconds
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from benchmarks._metrics import peak_rss, timed  # noqa: E402
from benchmarks.phantoms import make_phantom  # noqa: E402
from tagcast.segmentation import PHASES, segment  # noqa: E402

K = 5


def _sklearn(img):
    from sklearn.cluster import KMeans

    x = img.reshape(-1, 1)
    km, wall, cpu = timed(lambda: KMeans(n_clusters=K, n_init=1, algorithm="lloyd",
                                          random_state=0).fit(x))
    return wall, cpu, int(km.n_iter_)


def _memory(path: str) -> dict:
    """Run in a fresh process: peak tracemalloc and RSS growth of one ``segment`` call."""
    import tracemalloc

    img = np.load(path)
    segment(img[:8, :8] if img.ndim == 2 else img[:8, :8, :8], k=K)  # JIT from the disk cache
    rss0 = peak_rss()
    tracemalloc.start()
    segment(img, k=K)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss1 = peak_rss()
    return {"tracemalloc_peak": peak, "rss_growth": max(0, rss1 - rss0), "voxels": int(img.size)}


def bench(shape, *, memory=True, repeats=1) -> dict:
    ndim = len(shape)
    img, _ = make_phantom(shape[0], setting="medium", ndim=ndim, seed=0, supersample=1)
    segment(img[(slice(0, 8),) * ndim], k=K)  # warm the JIT (from the cache after the first run)
    best = None
    for _ in range(repeats):
        res, wall, cpu = timed(lambda: segment(img, k=K))
        if best is None or wall < best[1]:
            best = (res, wall, cpu)
    res, wall, cpu = best
    sk_wall, sk_cpu, sk_iter = _sklearn(img)
    row = {"shape": list(shape), "voxels": int(img.size), "wall": wall, "cpu": cpu,
           "phases": dict(res.report.phase_seconds), "sklearn_wall": sk_wall,
           "sklearn_cpu": sk_cpu, "sklearn_iter": sk_iter, "ratio_wall": wall / sk_wall,
           "objects": len(res.objects)}
    if memory:
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "img.npy")
            np.save(path, img)
            del img, res
            out = subprocess.run([sys.executable, __file__, "--_memory", path],
                                 capture_output=True, text=True, check=True)
            mem = json.loads(out.stdout.strip().splitlines()[-1])
        row["bytes_per_voxel_tracemalloc"] = mem["tracemalloc_peak"] / mem["voxels"]
        row["bytes_per_voxel_rss"] = mem["rss_growth"] / mem["voxels"]
    return row


def print_table(rows) -> None:
    print("| size | voxels | " + " | ".join(PHASES) + " | segment wall / CPU s | sklearn KMeans "
          "wall / CPU s (iters) | wall ratio | peak B/voxel (tracemalloc / RSS) |")
    print("|---|---|" + "---|" * len(PHASES) + "---|---|---|---|")
    for r in rows:
        size = "×".join(str(s) for s in r["shape"])
        mem = (f"{r['bytes_per_voxel_tracemalloc']:.1f} / {r['bytes_per_voxel_rss']:.1f}"
               if "bytes_per_voxel_rss" in r else "–")
        print(f"| {size} | {r['voxels']:,} | "
              + " | ".join(f"{r['phases'].get(p, 0):.3f}" for p in PHASES)
              + f" | {r['wall']:.2f} / {r['cpu']:.2f} | {r['sklearn_wall']:.2f} / "
              f"{r['sklearn_cpu']:.2f} ({r['sklearn_iter']}) | {r['ratio_wall']:.2f} | {mem} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="tiny smoke run")
    ap.add_argument("--json", help="also write the rows to this JSON file")
    ap.add_argument("--_memory", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args._memory:
        print(json.dumps(_memory(args._memory)))
        return 0
    shapes = [(32, 32, 32), (128, 128)] if args.quick else \
        [(128, 128, 128), (256, 256, 256), (512, 512), (2048, 2048)]
    rows = []
    for shape in shapes:
        rows.append(bench(shape, memory=True))
        print(f"done {shape}", file=sys.stderr)
    print(f"k={K}, default parameters, {os.cpu_count()} CPU(s); phase columns in seconds (wall)\n")
    print_table(rows)
    big = [r for r in rows if r["shape"] == [256, 256, 256]]
    if big:
        r = big[0]
        ok = r["ratio_wall"] <= 2.0 and r["bytes_per_voxel_rss"] <= 40 and \
            r["bytes_per_voxel_tracemalloc"] <= 40
        print(f"\n256³ target (wall ≤ 2× sklearn, ≤ 40 B/voxel): {'met' if ok else 'NOT met'} "
              f"(ratio {r['ratio_wall']:.2f}, {r['bytes_per_voxel_tracemalloc']:.1f} / "
              f"{r['bytes_per_voxel_rss']:.1f} B/voxel)")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
