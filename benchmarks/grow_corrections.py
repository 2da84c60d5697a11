"""Where a grow's errors sit after each correction round, and how much of them a disc fixes.

Runs issue 18's correction protocol (:func:`interactive_bench.run_protocol`'s seeds and discs)
with one ``adaptive`` :class:`SeedGrower` as the benchmark does, and per round prints:

- the wrong voxels split by truth → result: an object's voxels given to the background
  (``obj→bg``), background given to an object (``bg→obj``), one object's given to another
  (``obj→obj``);
- the error components the round's discs were placed in (false negatives / false positives of
  their object) and the share of their voxels the re-grow made right — for the grower and, on
  the same seeds, for skimage's Sobel watershed (how much a disc takes in each);
- on the wrong object voxels, the model cost (``margin_tables``, noise steps) of the true label
  and of the label that won, and the share where the true label's is the higher: whether the
  object models keep a correction from taking.

docs/grow.md ("Where corrections fail to take") has the figures.

    python3 -m benchmarks.grow_corrections --cases "synthetic: 3D nuclei"
    python3 -m benchmarks.grow_corrections --cases tuning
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

from tagcast.segmentation import SeedGrower  # noqa: E402

from benchmarks import grow_cases as gc  # noqa: E402
from benchmarks import interactive_bench as ib  # noqa: E402

BG = ib.BG


def error_split(pred, truth):
    """(obj→bg, bg→obj, obj→obj): wrong voxels by truth → result."""
    wrong = pred != truth
    return (int(np.count_nonzero(wrong & (truth > 0) & (pred == 0))),
            int(np.count_nonzero(wrong & (truth == 0) & (pred > 0))),
            int(np.count_nonzero(wrong & (truth > 0) & (pred > 0))))


def disc_components(pred, truth, ids, spacing):
    """Per object with an error: (object, its largest error component as a mask, 'FN'/'FP') —
    the component :func:`interactive_bench.corrective_disc` places the object's disc in."""
    out = []
    for obj in ids:
        found = ib.corrective_disc(pred, truth, obj, spacing)
        if found is None:
            continue
        comps, _ = ndi.label((pred == obj) != (truth == obj))
        comp = comps == int(np.argmax(np.bincount(comps.ravel())[1:])) + 1
        (x, y, z), _, _ = found
        out.append((obj, comp, "FN" if truth[x, y, z] == obj else "FP"))
    return out


def fixed_share(out, truth, components):
    """Share of the components' voxels that ``out`` has right for their object."""
    total = sum(int(c.sum()) for _, c, _ in components)
    right = sum(int(np.count_nonzero(((out == o) == (truth == o)) & c)) for o, c, _ in components)
    return right / total if total else float("nan")


def model_costs(run, pred, truth, bins):
    """(mean cost of the true label, mean cost of the winner, share true > winner) on the wrong
    object voxels, from the grower's last fit (``run['tables']``, negated costs)."""
    vals = run["values"]
    wrong = np.flatnonzero(((pred != truth) & (truth > 0)).ravel())
    if wrong.size == 0:
        return 0.0, 0.0, 0.0

    def cost(values):
        lab = np.searchsorted(vals, np.where(values == 0, BG, values))
        return -sum(run["tables"][lab, f, bins[f, wrong]] for f in range(bins.shape[0]))

    true_cost, won_cost = cost(truth.ravel()[wrong]), cost(pred.ravel()[wrong])
    return float(true_cost.mean()), float(won_cost.mean()), float(np.mean(true_cost > won_cost))


def analyse(case, *, rounds=5, log=print):
    """Per round (0 = the initial seeds): Dice, the error split, the discs' components and the
    share of them fixed (grower / watershed on the same seeds), the model costs."""
    img, truth, spacing, occupied = case
    ids = [int(i) for i in np.unique(truth) if i != 0]
    offsets = ib._disc_offsets(spacing)
    seeds = gc.draw_seeds(truth, occupied=occupied)
    grower = SeedGrower(img, spacing=spacing, method="adaptive")
    watershed = ib._watershed(img, spacing)
    pred = grower.grow(seeds, background=BG)
    rows, comps = [], []   # comps: the components the last round's discs were placed in
    for r in range(rounds + 1):
        row = {"round": r, "dice": float(ib.dice_per_object(pred, truth, ids).mean()),
               "split": error_split(pred, truth),
               "costs": model_costs(grower._last, pred, truth, grower._bins)}
        if r > 0:
            row.update(discs=[k for _, _, k in comps], fixed=fixed_share(pred, truth, comps),
                       fixed_watershed=fixed_share(watershed(seeds), truth, comps))
        rows.append(row)
        log(_fmt(row))
        if r == rounds:
            break
        comps = disc_components(pred, truth, ids, spacing)
        seeds, _ = ib.add_corrections(seeds, pred, truth, ids, spacing, offsets)
        pred = grower.grow(seeds, background=BG)
    return rows


def _fmt(row):
    s = (f"  round {row['round']}: Dice {row['dice']:.4f}; wrong obj→bg / bg→obj / obj→obj "
         f"{row['split'][0]} / {row['split'][1]} / {row['split'][2]}; model cost on wrong object "
         f"voxels: true label {row['costs'][0]:.2f}, winner {row['costs'][1]:.2f}, true higher "
         f"at {100 * row['costs'][2]:.0f} %")
    if "fixed" in row:
        fn = row["discs"].count("FN")
        s += (f"\n    discs {fn} FN / {len(row['discs']) - fn} FP: their components fixed "
              f"{100 * row['fixed']:.0f} % (watershed, same seeds: "
              f"{100 * row['fixed_watershed']:.0f} %)")
    return s


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default="synthetic: 3D nuclei,synthetic: touching equal mean",
                    help="'tuning', 'held-out' or comma-separated case names")
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args(argv)
    names = None if args.cases in ("tuning", "held-out") else args.cases.split(",")
    tuning, held, _ = ib.cases(names=names, report=lambda *a: None)
    chosen = held if args.cases == "held-out" else ({**tuning, **held} if names else tuning)
    if names and set(names) - set(chosen):
        raise SystemExit(f"grow_corrections: error: unknown case(s) "
                         f"{sorted(set(names) - set(chosen))}")
    for name, case in chosen.items():
        print(f"{name}:")
        analyse(case, rounds=args.rounds)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
