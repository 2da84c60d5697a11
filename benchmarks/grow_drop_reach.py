"""How far a correction round's change reaches when it lowers the mean Dice (issue 18, item 2).

Runs issue 18's correction protocol (:func:`interactive_bench.add_corrections`'s discs, the
benchmark's one grower per case: continued fronts and refits as there) for one method and, for
every round that lowers a case's mean Dice, prints:

- the round, the objects seeded, continued front or full grow, the new discs' kinds;
- the object that lost most, and every object whose Dice fell;
- the voxels whose label changed, split into those in a changed region (26-connected) that
  touches a new seed voxel (*near*: the new stroke's own reach) and the rest (*far*: no new
  stroke is connected to them through changed voxels — a refit's or a front's far effect);
- the voxels right before and wrong after, split the same way.

Then the totals by objects seeded (1, 2, ≥ 3) and by near/far.  ``--also`` runs more methods
on the same cases for their means and drops beside the first.

    python3 -m benchmarks.grow_drop_reach --cases tuning-9
    python3 -m benchmarks.grow_drop_reach --cases tuning-9 --also adaptive-keep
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
CUBE = np.ones((3, 3, 3), bool)


def reach(before, after, truth, fresh):
    """(changed near, changed far, lost near, lost far): voxels whose label changed, and those
    right before and wrong after, in changed regions touching a ``fresh`` seed voxel or not."""
    changed = before != after
    comps, _ = ndi.label(changed, CUBE)
    hit = np.unique(comps[ndi.binary_dilation(fresh, CUBE) & changed])
    near = np.isin(comps, hit[hit != 0]) & changed
    lost = (before == truth) & (after != truth)
    return (int(np.count_nonzero(near)), int(np.count_nonzero(changed & ~near)),
            int(np.count_nonzero(lost & near)), int(np.count_nonzero(lost & ~near)))


def trace(case, method, *, rounds=5, noc_cap=ib.NOC_CAP):
    """Dice per round and one row per drop for ``method`` on ``case``
    (:func:`interactive_bench.drop_trace`), with the objects that lost most and where the
    changed voxels lie (:func:`reach`)."""
    truth = case[1]

    def extra(step, delta):
        return {"losers": [(step.ids[k], round(float(delta[k]), 4))
                           for k in np.argsort(delta) if delta[k] < -1e-9][:4],
                "reach": reach(step.pred_before, step.pred, truth, step.fresh)}

    return ib.drop_trace(case, method, extra, rounds=rounds, noc_cap=noc_cap)


def _kind(n):
    return "1 object" if n == 1 else "2 objects" if n == 2 else ">= 3 objects"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default="tuning-9", help="an interactive_bench --cases list")
    ap.add_argument("--method", default=None, help="tagcast grow method (default: the default)")
    ap.add_argument("--also", default=None, help="comma-separated methods on the same cases")
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args(argv)
    from tagcast.segmentation import GROW_DEFAULT_METHOD
    methods = [args.method or GROW_DEFAULT_METHOD] + (args.also.split(",") if args.also else [])
    cases = ib.load_cases([c.strip() for c in args.cases.split(",")])
    totals = {m: {"r0": [], "r5": [], "drops": 0, "drops_R": 0} for m in methods}
    split = {}
    for cname, case in cases.items():
        for m in methods:
            dice, drops = trace(case, m, rounds=args.rounds)
            t = totals[m]
            t["r0"].append(dice[0])
            t["r5"].append(dice[min(args.rounds, len(dice) - 1)])
            t["drops"] += len(drops)
            t["drops_R"] += sum(1 for row in drops if row["round"] <= args.rounds)
            print(f"{cname} / {m}: " + " → ".join(f"{d:.3f}" for d in dice)
                  + f"  drops {len(drops)}", flush=True)
            if m != methods[0]:
                continue
            for row in drops:
                cn, cf, ln, lf = row["reach"]
                print(f"    round {row['round']}: {row['delta']:+.4f} ({_kind(row['objects'])}, "
                      f"{'full grow' if row['full'] else 'continued'}, discs {row['discs']}); "
                      f"losers {row['losers']}; changed near/far {cn}/{cf}; "
                      f"right→wrong near/far {ln}/{lf}", flush=True)
                key = (_kind(row["objects"]), "full" if row["full"] else "continued",
                       "far" if lf > ln else "near")
                split.setdefault(key, [0, 0.0])
                split[key][0] += 1
                split[key][1] += row["delta"]
    print(f"\nDrops of {methods[0]} by (objects, grow, where most right→wrong voxels are):")
    for key in sorted(split):
        print(f"  {key[0]}, {key[1]}, {key[2]}: {split[key][0]} (Dice {split[key][1]:+.4f})")
    print(f"\nMeans over {len(cases)} cases (round 0 / round {args.rounds} / drops all rounds / "
          f"drops in rounds 1-{args.rounds}):")
    for m, t in totals.items():
        print(f"  {m}: {np.mean(t['r0']):.4f} / {np.mean(t['r5']):.4f} / {t['drops']} / "
              f"{t['drops_R']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
