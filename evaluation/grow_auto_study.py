"""The `auto` grow's choices on tuning-2: variants of its settings, its bias, its cost.

docs/grow.md "A choice by seed cross-validation (`auto`)".  Three studies, tuning-2 only (never
held-out-3):

``variants`` (default)
    interactive_bench's protocol (:func:`benchmarks.interactive_bench.run_protocol`) for
    ``auto`` with :mod:`tagcast.segmentation.grow_auto`'s settings changed (``--margin``,
    ``--folds``, ``--every-fold``, ``--no-background-score``, ``--cv-max-voxels``), printing per
    case the Dice after rounds 0…5, the drops and auto's choice per grow (A adaptive, W
    sobel-watershed), then the means over the cases.
``bias``
    per grow of that run, both candidates' full grows scored against the truth beside the
    folds' scores: where the folds prefer the watershed although its Dice on those very seeds
    is lower (the corrections' bias).
``cost``
    first grow and re-grow after one stroke on ``grow_cases.timing_volume(N)``, CPU
    (``time.process_time``) and peak RSS, adaptive / sobel-watershed / auto each in a fresh
    process.

    python3 -m evaluation.grow_auto_study --margin 0.05
    python3 -m evaluation.grow_auto_study --study bias --cases "shared CT organs"
    python3 -m evaluation.grow_auto_study --study cost --n 160
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time

import numpy as np

LETTER = {"adaptive": "A", "sobel-watershed": "W"}


def _configure(args):
    from tagcast.segmentation import grow_auto as ga

    ga.MARGIN = args.margin if args.margin is not None else ga.MARGIN
    ga.FOLDS = args.folds if args.folds is not None else ga.FOLDS
    ga.EVERY_FOLD = bool(args.every_fold)
    ga.SCORE_BACKGROUND = not args.no_background_score
    if args.cv_max_voxels is not None:
        ga.CV_MAX_VOXELS = args.cv_max_voxels
    return ga


def _cases(names):
    from benchmarks import interactive_bench as ib

    wanted = ib.case_names(names or ["tuning-2"])
    held3 = set(getattr(ib, "HELD_OUT_REAL_3", ()))
    if held3 & set(wanted):
        raise SystemExit("grow_auto_study: error: held-out-3 cases are for the judging run only")
    tuning, held, _ = ib.cases(False, wanted)
    held2, _ = ib.second_held_out_cases(False, wanted)
    every = {**tuning, **held, **held2}
    return {n: every[n] for n in wanted if n in every}


def _auto_factory(log, truth_check=None):
    from benchmarks import interactive_bench as ib
    from tagcast.segmentation import SeedGrower

    def make(img, spacing):
        grower = SeedGrower(img, spacing=spacing, method="auto")

        def grow(seeds):
            bg = ib.BG if (seeds == ib.BG).any() else None
            out = grower.grow(seeds, background=bg)
            entry = {"choice": grower._body.last_choice, "scores": grower._body.last_scores}
            if truth_check is not None:
                entry.update(truth_check(img, spacing, seeds, bg))
            log.append(entry)
            return out
        return grow
    return make


def run_variants(args, bias=False):
    from benchmarks import interactive_bench as ib
    from tagcast.segmentation import grow_from_seeds

    _configure(args)
    results = {}
    for name, case in _cases(args.cases).items():
        truth = case[1]
        ids = [int(i) for i in np.unique(truth) if i]

        def check(img, spacing, seeds, bg, truth=truth, ids=ids):
            return {m: float(ib.dice_per_object(grow_from_seeds(
                img, seeds, background=bg, spacing=spacing, method=m), truth, ids).mean())
                for m in LETTER}
        log = []
        c0 = time.process_time()
        res = ib.run_protocol(_auto_factory(log, check if bias else None), case, rounds=5,
                              noc_cap=10)
        res["cpu_s"] = round(time.process_time() - c0, 2)
        res["grows"] = log
        results[name] = res
        line = "".join(LETTER.get(e["choice"], "?") for e in log)
        print(f"{name}: " + " ".join(f"{d:.3f}" for d in res["dice"][:6])
              + f"  drops {res['drops']}  cpu {res['cpu_s']} s  {line}", flush=True)
        if bias:
            for k, e in enumerate(log):
                s = e["scores"] or {}
                lead = s.get("sobel-watershed", 0) - s.get("adaptive", 0) if s else 0.0
                print(f"    grow {k}: folds W-A {lead:+.3f}  Dice W-A "
                      f"{e['sobel-watershed'] - e['adaptive']:+.3f}  chose {e['choice']}")
    r0 = np.mean([r["dice"][0] for r in results.values()])
    r5 = np.mean([r["dice"][5] for r in results.values()])
    drops = sum(r["drops"] for r in results.values())
    early = sum(sum(1 for a, b in zip(r["dice"][:6], r["dice"][1:6]) if b < a - 1e-9)
                for r in results.values())
    print(f"\nmean over {len(results)} cases: r0 {r0:.4f}  r5 {r5:.4f}  drops {drops} "
          f"(rounds 1-5: {early})  cpu {sum(r['cpu_s'] for r in results.values()):.1f} s  "
          f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
    return results


def _cost_one(n, method):
    from benchmarks import grow_cases as gc
    from tagcast.segmentation import SeedGrower

    img, seeds = gc.timing_volume(n)
    bg = gc.BACKGROUND
    stroke = seeds.copy()
    obj = seeds[(seeds > 0) & (seeds != bg)][0]
    x, y, z = np.argwhere(seeds == obj)[0]
    stroke[x, max(y - 4, 0):y - 1, z:z + 3] = obj
    crop = slice(max(x - 8, 0), x + 8)         # numba's one-time JIT before timing, as the bench
    SeedGrower(img[crop], method=method).grow(seeds[crop], background=bg)
    c0 = time.process_time()
    grower = SeedGrower(img, method=method)
    grower.grow(seeds, background=bg)
    first = time.process_time() - c0
    c0 = time.process_time()
    grower.grow(stroke, background=bg)
    body = grower._body
    return {"method": method, "first_cpu_s": round(first, 3),
            "regrow_cpu_s": round(time.process_time() - c0, 3),
            "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024),
            "choice": getattr(body, "last_choice", None),
            "cv_grid_factor": getattr(body, "_factor", None)}


def run_cost(n):
    rows = []
    for method in ("adaptive", "sobel-watershed", "auto"):
        proc = subprocess.run([sys.executable, "-m", "evaluation.grow_auto_study", "--study",
                               "cost-one", "--n", str(n), "--method", method],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            raise SystemExit(proc.stderr[-2000:])
        rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    base = rows[0]["first_cpu_s"]
    print(f"| method ({n}³) | first grow CPU s | ÷ adaptive | re-grow after one stroke CPU s "
          "| re-grow ÷ its first | peak RSS MB |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['method']} | {r['first_cpu_s']:.2f} | {r['first_cpu_s'] / base:.2f} | "
              f"{r['regrow_cpu_s']:.3f} | {r['regrow_cpu_s'] / r['first_cpu_s']:.3f} | "
              f"{r['peak_rss_mb']} |")
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--study", choices=("variants", "bias", "cost", "cost-one"),
                    default="variants")
    ap.add_argument("--cases", type=lambda s: [c.strip() for c in s.split(",")], default=None,
                    help="case names or one group (default tuning-2; never held-out-3)")
    ap.add_argument("--margin", type=float, default=None)
    ap.add_argument("--folds", type=int, default=None)
    ap.add_argument("--every-fold", action="store_true")
    ap.add_argument("--no-background-score", action="store_true")
    ap.add_argument("--cv-max-voxels", type=int, default=None)
    ap.add_argument("--n", type=int, default=160, help="cost: the timing volume's edge")
    ap.add_argument("--method", default="auto", help=argparse.SUPPRESS)
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    if args.study == "cost-one":
        print(json.dumps(_cost_one(args.n, args.method)))
        return 0
    out = run_cost(args.n) if args.study == "cost" else run_variants(args, args.study == "bias")
    if args.json:
        from pathlib import Path

        Path(args.json).write_text(json.dumps(out, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
