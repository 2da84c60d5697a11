"""Why the default's correction rounds lower the mean Dice: every drop of a method on a case set.

Runs issue 18's correction protocol (:func:`interactive_bench.protocol_rounds`: its seeds and
discs, the benchmark's one grower per case, continued fronts and refits as there) and, for every
round that lowers a case's mean Dice, prints what the round was and where it lost:

- the objects seeded, whether the grow continued the front or refitted (a full grow), and the
  values of the round's new discs (object or background);
- the voxels right before and wrong after, split by what they became — the background (an
  object shrank) or an object (one grew) — and, of those, the share inside a changed region
  (voxels whose label changed, 26-connected) on or next to a new *background* disc: the voxels
  a background correction flooded;
- their distance to the round's new discs (≤ 5 / 5–20 / > 20 mm).

Then the totals: drops by objects seeded (1, 2, ≥ 3), by continued / full grow, and by what the
largest loss went to.  A second method (``--also``) is run on the same seeds for its drops and
means beside the first.

    python3 -m benchmarks.grow_bgedge_study --cases tuning-8
    python3 -m benchmarks.grow_bgedge_study --cases tuning-8 --method adaptive-walk --also adaptive-bgedge
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy import ndimage as ndi

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from benchmarks import interactive_bench as ib  # noqa: E402

BG = ib.BG
DIST_BINS_MM = (5.0, 20.0)
CUBE = np.ones((3, 3, 3), bool)


def lost_split(before, after, truth, seeds_before, seeds_after, spacing):
    """Voxels right before and wrong after: (count, to background, to an object, flooded from a
    new background disc, [≤ 5, 5–20, > 20 mm from the new discs])."""
    lost = (before == truth) & (after != truth)
    fresh = (seeds_after != 0) & (seeds_before == 0)
    to_bg = int(np.count_nonzero(lost & (after == 0)))
    changed = before != after
    comps, _ = ndi.label(changed, CUBE)
    near_disc = ndi.binary_dilation(fresh & (seeds_after == BG), CUBE)   # on it or touching it
    hit = np.unique(comps[near_disc & changed])
    from_bg_disc = int(np.count_nonzero(lost & np.isin(comps, hit[hit != 0])))
    bins = [0] * (len(DIST_BINS_MM) + 1)
    if lost.any() and fresh.any():
        dist = ndi.distance_transform_edt(~fresh, sampling=spacing)[lost]
        edges = (-1.0,) + DIST_BINS_MM + (np.inf,)
        bins = [int(((dist > a) & (dist <= b)).sum()) for a, b in zip(edges, edges[1:])]
    n = int(np.count_nonzero(lost))
    return n, to_bg, n - to_bg, from_bg_disc, bins


def trace(case, method, *, rounds=5, noc_cap=ib.NOC_CAP):
    """The protocol's rounds for ``method`` on ``case``: Dice per round and one row per drop
    (:func:`interactive_bench.drop_trace`), with the object that lost most and where its lost
    voxels lie (:func:`lost_split`)."""
    truth, spacing = case[1], case[2]

    def extra(step, delta):
        return {"loser": (step.ids[int(np.argmin(delta))], float(delta.min())),
                "lost": lost_split(step.pred_before, step.pred, truth,
                                   step.seeds_before, step.seeds, spacing)}

    return ib.drop_trace(case, method, extra, rounds=rounds, noc_cap=noc_cap)


def _kind(n):
    return "1 object" if n == 1 else "2 objects" if n == 2 else ">= 3 objects"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default="tuning-8", help="an interactive_bench --cases list")
    ap.add_argument("--method", default=None, help="tagcast grow method (default: the default)")
    ap.add_argument("--also", default=None, help="a second method on the same seeds")
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args(argv)
    from tagcast.segmentation import GROW_DEFAULT_METHOD
    methods = [args.method or GROW_DEFAULT_METHOD] + ([args.also] if args.also else [])
    cases = ib.load_cases([c.strip() for c in args.cases.split(",")])
    totals = {m: {"r0": [], "r5": [], "drops": 0} for m in methods}
    split = {}
    for cname, case in cases.items():
        for m in methods:
            dice, drops = trace(case, m, rounds=args.rounds)
            t = totals[m]
            t["r0"].append(dice[0])
            t["r5"].append(dice[min(args.rounds, len(dice) - 1)])
            t["drops"] += len(drops)
            print(f"{cname} / {m}: " + " → ".join(f"{d:.3f}" for d in dice)
                  + f"  drops {len(drops)}", flush=True)
            if m != methods[0]:
                continue
            for row in drops:
                n, to_bg, to_obj, from_bg, bins = row["lost"]
                print(f"    round {row['round']}: {row['delta']:+.4f} ({_kind(row['objects'])}, "
                      f"{'full grow' if row['full'] else 'continued'}, discs {row['discs']}); "
                      f"object {row['loser'][0]} {row['loser'][1]:+.4f}; lost {n} voxels: "
                      f"{to_bg} to the background, {to_obj} to an object, {from_bg} flooded "
                      f"from a new background disc; ≤5 / 5–20 / >20 mm: {bins}")
                key = (_kind(row["objects"]), "full" if row["full"] else "continued",
                       "from a background disc" if from_bg * 2 > n else
                       "to the background" if to_bg * 2 > n else "to an object")
                split[key] = split.get(key, 0) + 1
    print(f"\nDrops of {methods[0]} by (objects, grow, where most lost voxels went):")
    for key in sorted(split):
        print(f"  {key[0]}, {key[1]}, {key[2]}: {split[key]}")
    print(f"\nMeans over {len(cases)} cases (round 0 / round {args.rounds} / drops):")
    for m, t in totals.items():
        print(f"  {m}: {np.mean(t['r0']):.4f} / {np.mean(t['r5']):.4f} / {t['drops']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
