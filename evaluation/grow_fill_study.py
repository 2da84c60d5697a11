"""The ``"adaptive-fill"`` study (docs/grow.md "Rims the models refuse, filled where growcut
agrees"): interactive_bench's protocol on a case group for variants of grow_fill's constants,
one process, so every variant sees the same cases and seeds.

    nice -n 10 python3 -m evaluation.grow_fill_study --cases tuning-9 --variants "1.0,mean;0.5,mean;1.0,median"

A variant is ``CLOSER,STAT`` (STAT ``mean``: mean/SD, ``median``: median/MAD).  Prints per case
Dice after rounds 0…5 and drops, then the means over all cases; ``--json`` keeps them."""

from __future__ import annotations

import argparse
import json

import numpy as np

from benchmarks import interactive_bench as ib
from tagcast.segmentation import grow_fill


def _variant_factory(closer, robust):
    base = ib.method_factories(["adaptive-fill"])["adaptive-fill"]

    def make(img, spacing):
        grow = base(img, spacing)

        def set_and_grow(seeds):   # the constants are read at grow time
            grow_fill.CLOSER, grow_fill.ROBUST = closer, robust
            return grow(seeds)
        return set_and_grow
    return make


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default="tuning-9")
    ap.add_argument("--variants", default="1.0,mean")
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    factories = {}
    for v in args.variants.split(";"):
        closer, stat = v.split(",")
        factories[f"fill {closer} {stat}"] = _variant_factory(float(closer), stat == "median")
    results = ib.run_all(ib.load_cases([args.cases]), factories, rounds=5, noc_cap=ib.NOC_CAP,
                         rw_max_voxels=0)
    for name in factories:
        rows = [r[name] for r in results.values() if name in r]
        print(f"{name}: {len(rows)} cases, round 0 {np.mean([r['dice'][0] for r in rows]):.4f}, "
              f"round 5 {np.mean([r['dice'][5] for r in rows]):.4f}, drops (all rounds run) "
              f"{sum(r['drops'] for r in rows)}, seed changes {sum(r['seed_changes'] for r in rows)}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(results, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
