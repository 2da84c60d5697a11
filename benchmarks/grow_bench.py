"""Grow from seeds: tagcast's grow next to the marker watershed and the random walker, same run.

On the shared CT (21 organs of ≥ 500 voxels, when /work/shared/data/totalseg is there) and four
synthetic cases (touching objects of equal mean, a lesion inside an organ, 3D instance nuclei,
two MR-like tissues under a bias field), all seeded by :func:`grow_cases.draw_seeds` (three
3×3 discs per object, sparse background dots far from every object), it prints per method the
mean Dice over the objects, how many objects reach Dice > 0.7 and the wall time:

* ``adaptive`` (the default), ``geodesic``, ``growcut`` and ``blobs``:
  :func:`tagcast.segmentation.grow_from_seeds`;
* ``watershed``: ``skimage.segmentation.watershed(sobel(image), markers=seeds)``;
* ``random walker``: ``skimage.segmentation.random_walker(image, seeds, mode="cg_mg")``
  (default β and tolerance; the multigrid mode needs pyamg, in the ``bench`` extra).

Then the timing row on a 256³ nuclei volume: the first grow (features included), a re-grow
after one added 3×3 stroke (a fresh :class:`SeedGrower` whose first grow is timed, then the
stroke), and the watershed (Sobel included), with wall and CPU seconds, ratios and peak RSS.

    python3 -m benchmarks.grow_bench               # full: CT, 64³ synthetic, 256³ timing
    python3 -m benchmarks.grow_bench --quick       # 24³ synthetic, 48³ timing, no CT
    python3 -m benchmarks.grow_bench --json out.json
    python3 -m benchmarks.grow_bench --sweep       # the geodesic's options, mean Dice per case
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from tagcast.segmentation import GROW_DEFAULT_METHOD, GROW_METHODS, SeedGrower, grow_from_seeds

from benchmarks import grow_cases as gc

METHOD_ORDER = ("adaptive", "geodesic", "growcut", "blobs", "watershed", "random walker")


def _timed(fn):
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w0, time.process_time() - c0


def _peak_rss_mb() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def run_method(name, img, seeds, spacing):
    """Labels of one method (background seeds → 0)."""
    from skimage.filters import sobel
    from skimage.segmentation import random_walker, watershed

    if name in GROW_METHODS:
        return grow_from_seeds(img, seeds, background=gc.BACKGROUND, spacing=spacing,
                               method=name)
    if name == "watershed":
        out = watershed(sobel(img), markers=seeds)
    else:  # multigrid-preconditioned CG (pyamg, the bench extra): 'cg_j' took minutes on 24³
        # skimage returns 1..K in the order of the sorted seed values: map back to the values
        vals = np.unique(seeds[seeds != 0])
        out = random_walker(img, np.searchsorted(vals, seeds) + (seeds != 0), mode="cg_mg")
        out = np.concatenate([[0], vals])[np.clip(out, 0, vals.size)]
    return np.where(out == gc.BACKGROUND, 0, out)


def dice_per_object(pred, truth):
    ids = np.unique(truth[truth > 0])
    return np.array([2 * np.sum((pred == i) & (truth == i))
                     / (np.sum(pred == i) + np.sum(truth == i)) for i in ids])


def quality(cases, methods):
    rows = []
    for case, (img, truth, spacing, occupied) in cases.items():
        seeds = gc.draw_seeds(truth, occupied=occupied)
        for m in methods:
            pred, wall, cpu = _timed(lambda m=m, img=img, seeds=seeds, spacing=spacing:
                                     run_method(m, img, seeds, spacing))
            d = dice_per_object(pred, truth)
            rows.append({"case": case, "method": m, "mean_dice": round(float(d.mean()), 3),
                         "over_07": int((d > 0.7).sum()), "objects": int(d.size),
                         "wall_s": round(wall, 2), "cpu_s": round(cpu, 2)})
    return rows


SWEEP = [("default", {}), ("relief σ 0.5", {"relief_sigma": 0.5}),
         ("relief σ 0.7", {"relief_sigma": 0.7}), ("relief σ 0.8", {"relief_sigma": 0.8}),
         ("relief σ 1.0", {"relief_sigma": 1.0}),
         ("relief σ 0.5 + 1.0", {"relief_sigma": (0.5, 1.0)}),
         ("texture band off", {"texture_band": None}),
         ("texture band 5", {"texture_band": 5.0}), ("texture band 12", {"texture_band": 12.0}),
         ("+ intensity band 8", {"intensity_band": 8.0}),
         ("+ intensity band 5", {"intensity_band": 5.0})]


def sweep(cases):
    """Mean Dice of the geodesic grow per option variant (rows) and case (columns)."""
    seeds = {name: gc.draw_seeds(c[1], occupied=c[3]) for name, c in cases.items()}
    print("| variant | " + " | ".join(cases) + " |")
    print("|---|" + "---|" * len(cases))
    ws = [dice_per_object(run_method("watershed", c[0], seeds[k], c[2]), c[1]).mean()
          for k, c in cases.items()]
    print("| marker watershed | " + " | ".join(f"{d:.3f}" for d in ws) + " |")
    table = {}
    for label, options in SWEEP:
        row = [dice_per_object(grow_from_seeds(c[0], seeds[k], background=gc.BACKGROUND,
                                               spacing=c[2], method="geodesic", **options),
                               c[1]).mean()
               for k, c in cases.items()]
        table[label] = [round(float(d), 3) for d in row]
        print(f"| {label} | " + " | ".join(f"{d:.3f}" for d in row) + " |")
    return table


def timing(n):
    from skimage.filters import sobel
    from skimage.segmentation import watershed

    img, seeds = gc.timing_volume(n)
    _, ws_wall, ws_cpu = _timed(lambda: watershed(sobel(img), markers=seeds))
    grower = SeedGrower(img, method=GROW_DEFAULT_METHOD)
    _, g_wall, g_cpu = _timed(lambda: grower.grow(seeds, background=gc.BACKGROUND))
    stroke = seeds.copy()
    obj = seeds[(seeds > 0) & (seeds != gc.BACKGROUND)][0]
    z, y, x = np.argwhere(seeds == obj)[0]
    stroke[z, max(y - 4, 0):y - 1, x:x + 3] = obj  # a 3×3 stroke beside the object's first disc
    _, r_wall, r_cpu = _timed(lambda: grower.grow(stroke, background=gc.BACKGROUND))
    return {"size": f"{n}³", "watershed_wall_s": round(ws_wall, 2),
            "watershed_cpu_s": round(ws_cpu, 2), "grow_wall_s": round(g_wall, 2),
            "grow_cpu_s": round(g_cpu, 2), "regrow_wall_s": round(r_wall, 3),
            "regrow_cpu_s": round(r_cpu, 3), "regrow_incremental": grower.last_was_incremental,
            "grow_over_watershed": round(g_wall / ws_wall, 2),
            "regrow_over_grow": round(r_wall / g_wall, 3), "peak_rss_mb": round(_peak_rss_mb())}


def print_tables(rows, time_row):
    print("| case | method | mean Dice | objects > 0.7 | wall s | CPU s |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['case']} | {r['method']} | {r['mean_dice']:.3f} | "
              f"{r['over_07']} of {r['objects']} | {r['wall_s']:.2f} | {r['cpu_s']:.2f} |")
    print()
    print("| case | geodesic − watershed (mean Dice) |")
    print("|---|---|")
    for case in dict.fromkeys(r["case"] for r in rows):
        by = {r["method"]: r["mean_dice"] for r in rows if r["case"] == case}
        if "geodesic" in by and "watershed" in by:
            print(f"| {case} | {by['geodesic'] - by['watershed']:+.3f} |")
    print()
    t = time_row
    print("| volume | watershed wall / CPU s | first grow wall / CPU s | re-grow wall / CPU s "
          "| grow ÷ watershed | re-grow ÷ grow | peak RSS MB |")
    print("|---|---|---|---|---|---|---|")
    print(f"| {t['size']} | {t['watershed_wall_s']} / {t['watershed_cpu_s']} | "
          f"{t['grow_wall_s']} / {t['grow_cpu_s']} | {t['regrow_wall_s']} / {t['regrow_cpu_s']}"
          f"{'' if t['regrow_incremental'] else ' (full)'} | {t['grow_over_watershed']} | "
          f"{t['regrow_over_grow']} | {t['peak_rss_mb']} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small synthetic cases, no CT")
    ap.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    ap.add_argument("--no-random-walker", action="store_true", help="skip the random walker")
    ap.add_argument("--sweep", action="store_true", help="only the option sweep of the geodesic "
                    "grow (plus noisier lesion and MR cases)")
    args = ap.parse_args(argv)
    n = 24 if args.quick else 64
    # warm the numba kernels (cached on disk: a user pays this once per machine)
    grow_from_seeds(np.arange(64.0).reshape(4, 4, 4), np.eye(4, dtype=np.int32)[None].repeat(4, 0))
    cases = {}
    if not args.quick:
        ct = gc.ct_case()
        if ct is None:
            print(f"(no shared CT under {gc.TOTALSEG}: CT row skipped)")
        else:
            cases["CT organs"] = ct
    cases.update({name: make(n=n) for name, make in gc.SYNTHETIC.items()})
    if args.sweep:
        cases["lesion, noise 20"] = gc.lesion_case(n=n, noise=20.0)
        cases["MR bias, noise 20"] = gc.mr_bias_case(n=n, noise=20.0)
        table = sweep(cases)
        if args.json:
            Path(args.json).write_text(json.dumps({"sweep": table, "cases": list(cases)},
                                                  indent=2))
        return 0
    methods = [m for m in METHOD_ORDER if not (args.no_random_walker and m == "random walker")]
    rows = quality(cases, methods)
    time_row = timing(48 if args.quick else 256)
    print_tables(rows, time_row)
    if args.json:
        Path(args.json).write_text(json.dumps({"quality": rows, "timing": time_row}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
