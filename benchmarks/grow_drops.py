"""Why a correction round lowers the mean Dice: per drop, which object lost, where, and why.

Runs issue 18's correction protocol (:func:`interactive_bench.protocol_rounds`: its seeds and
discs) with one ``adaptive`` :class:`SeedGrower` re-growing as the benchmark does (continued front
while the models stay as fitted, a refit and a full flood once a seed count grew 1.5×), and at
every round also three exact grows on a second grower (same features):

- ``E_prev``: a fresh grow of the previous round's seeds;
- ``E_frozen``: a fresh grow of this round's seeds with the models fitted on the previous
  round's seeds (what the new discs do by themselves: the flood and the seeds);
- ``E_new``: a fresh grow of this round's seeds, models refitted on them (what the viewer's
  exact re-grow shows).

So a round's exact change splits into *seeds* (``E_frozen − E_prev``) and *refit*
(``E_new − E_frozen``); *order* is the benchmark's continued front against ``E_new``.  For each
round that lowered the benchmark's mean Dice it prints the objects that lost, and the voxels
that were right before and wrong after, binned by their distance (mm) to the round's new seed
voxels.

    python3 -m benchmarks.grow_drops --cases tuning
    python3 -m benchmarks.grow_drops --cases held-out --method adaptive@6
"""

from __future__ import annotations

import argparse
import functools
import sys
from pathlib import Path

import numpy as np
from scipy import ndimage as ndi

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from tagcast.segmentation import SeedGrower  # noqa: E402
from tagcast.segmentation import grow_models as gm  # noqa: E402

from benchmarks import interactive_bench as ib  # noqa: E402

BG = ib.BG
DIST_BINS_MM = (5.0, 20.0)


def _grow(grower, seeds, tables=None):
    """A fresh grow of ``seeds`` on ``grower``'s features; ``tables`` replaces the model fit."""
    grower.reset_front()
    bg = BG if (seeds == BG).any() else None
    if tables is None:
        return grower.grow(seeds, background=bg)
    real = gm.margin_tables
    gm.margin_tables = lambda *a, **k: tables
    try:
        return grower.grow(seeds, background=bg)
    finally:
        gm.margin_tables = real


def _mean_dice(pred, truth, ids):
    return float(ib.dice_per_object(pred, truth, ids).mean())


def _where_lost(before, after, truth, new_seeds, spacing):
    """Voxels right before and wrong after, binned by distance (mm) to the new seed voxels."""
    lost = (before == truth) & (after != truth)
    if not lost.any() or not new_seeds.any():
        return int(lost.sum()), [0] * (len(DIST_BINS_MM) + 1)
    dist = ndi.distance_transform_edt(~new_seeds, sampling=spacing)[lost]
    edges = (-1.0,) + DIST_BINS_MM + (np.inf,)
    return int(lost.sum()), [int(((dist > a) & (dist <= b)).sum())
                             for a, b in zip(edges, edges[1:])]


def diagnose(case, *, method="adaptive", connectivity=None, rounds=5, noc_cap=10, log=print):
    """Per round: benchmark Dice, E_prev / E_frozen / E_new, refit or not; drops explained."""
    img, truth, spacing, _ = case
    bench = SeedGrower(img, spacing=spacing, method=method, connectivity=connectivity)
    exact = SeedGrower(img, spacing=spacing, method=method, connectivity=connectivity)
    rows, before = [], None
    for step in ib.protocol_rounds(lambda *_: functools.partial(bench.grow, background=BG),
                                   case, rounds=rounds, noc_cap=noc_cap):
        if step.added:
            rows.append(_explain(step, before, exact, not bench.last_was_incremental, truth,
                                 spacing))
        before = step.dice
    return rows


def _explain(step, before, exact, refit, truth, spacing):
    """One round's row: the benchmark's Dice before and after, the three exact grows on
    ``exact`` (a second grower), and for a drop the losers and where the voxels were lost."""
    ids, seeds, new = step.ids, step.seeds_before, step.seeds
    pred, out = step.pred_before, step.pred
    e_prev = _grow(exact, seeds)
    old_tables = exact._last["tables"].copy()
    e_frozen = _grow(exact, new, old_tables)
    e_new = _grow(exact, new)
    d = step.dice
    row = {"round": step.number, "before": before, "after": d, "refit": refit,
           "E_prev": _mean_dice(e_prev, truth, ids),
           "E_frozen": _mean_dice(e_frozen, truth, ids),
           "E_new": _mean_dice(e_new, truth, ids),
           "seed_changes": ib._seed_changes(out, new) + ib._seed_changes(e_new, new)}
    if d < before - 1e-9:
        per = step.per_object - ib.dice_per_object(pred, truth, ids)
        losers = [(ids[k], round(float(per[k]), 4)) for k in np.argsort(per)[:3] if per[k] < 0]
        fresh_disc = step.fresh
        row.update(drop=True, losers=losers,
                   disc_for=[int(v) for v in np.unique(new[fresh_disc])],
                   lost_bench=_where_lost(pred, out, truth, fresh_disc, spacing),
                   lost_seeds=_where_lost(e_prev, e_frozen, truth, fresh_disc, spacing),
                   lost_refit=_where_lost(e_frozen, e_new, truth, fresh_disc, spacing))
    return row


def _fmt(row):
    s = (f"round {row['round']}: {row['before']:.4f} → {row['after']:.4f} "
         f"({'refit' if row['refit'] else 'continued'}); exact: prev {row['E_prev']:.4f}, "
         f"frozen models {row['E_frozen']:.4f} (seeds {row['E_frozen'] - row['E_prev']:+.4f}), "
         f"refit {row['E_new']:.4f} (refit {row['E_new'] - row['E_frozen']:+.4f}); "
         f"order {row['after'] - row['E_new']:+.4f}")
    if row.get("drop"):
        s += (f"\n    DROP: losers {row['losers']}; discs valued {row['disc_for']}; voxels "
              f"right→wrong (≤5 / 5–20 / >20 mm from the new discs): bench "
              f"{row['lost_bench']}, seeds {row['lost_seeds']}, refit {row['lost_refit']}")
    return s


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default="tuning", help="tuning, held-out or comma-separated names")
    ap.add_argument("--method", default="adaptive", help="tagcast method, NAME@K for K "
                    "neighbours")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="set a grow_models / grow constant for the run (experiments)")
    ap.add_argument("--brief", action="store_true", help="totals only")
    args = ap.parse_args(argv)
    from tagcast.segmentation import grow as grow_module
    for item in args.set:
        key, _, value = item.partition("=")
        mod = gm if hasattr(gm, key) else grow_module
        old = getattr(mod, key)
        setattr(mod, key, type(old)(value))
    method, _, conn = args.method.partition("@")
    names = [c.strip() for c in args.cases.split(",")]
    if names in (["tuning"], ["held-out"]):
        every_t, every_h, _ = ib.cases(True)
        synth = every_t if names == ["tuning"] else every_h
        names = list(ib.TUNING_REAL if names == ["tuning"] else ib.HELD_OUT_REAL) + list(synth)
    tuning, held, _ = ib.cases(False, names)
    totals = {"rounds": 0, "drops": 0, "drops_refit": 0, "exact_drops": 0}
    r5 = {}
    for cname, case in {**tuning, **held}.items():
        print(f"\n## {cname} ({'tuning' if cname in tuning else 'held out'})")
        rows = diagnose(case, method=method, connectivity=int(conn) if conn else None,
                        rounds=args.rounds)
        at = [row for row in rows if row["round"] <= args.rounds]
        r5[cname] = (at[-1]["after"], at[-1]["E_new"]) if at else (float("nan"),) * 2
        for row in rows:
            if not args.brief:
                print(_fmt(row))
            totals["rounds"] += 1
            totals["drops"] += bool(row.get("drop"))
            totals["drops_refit"] += bool(row.get("drop")) and row["refit"]
            totals["exact_drops"] += row["E_new"] < row["E_prev"] - 1e-9
    for cname, (b, e) in r5.items():
        print(f"round {args.rounds}: {cname}: bench {b:.4f}, exact {e:.4f}")
    print(f"mean round {args.rounds}: bench {np.mean([v[0] for v in r5.values()]):.4f}, "
          f"exact {np.mean([v[1] for v in r5.values()]):.4f}")
    print(f"\nTotals: {totals}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
