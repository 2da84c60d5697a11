"""Boundary-error study (paper Fig. 28, with a classification metric): how often each ID
sampling rule gives the wrong object at random points, against the analytic ground truth.

The analytic phantom (:mod:`evaluation.analytic_phantom`) is downsampled to a label grid
(majority of ``supersample``³ points per voxel).  Random points in continuous voxel coordinates
are classified by each rule of :mod:`tagcast.renderer.sampling_reference` on that grid and compared with the
phantom's exact label at the same point (mm).  ``rgba`` counts as correct only where the
interpolated colour equals the true object's LUT colour (within half an 8-bit step), i.e. it is
charged for blended colours.  Errors are split by the number of distinct IDs among the point's
8 cell corners: 1 (simple cell), 2, and 3 or more.

Usage::

    python3 -m evaluation.interpolation_study                  # table, 1e3 … 1e6 points
    python3 -m evaluation.interpolation_study --json           # one JSON document
    python3 -m evaluation.interpolation_study --quick          # tiny, for tests
    python3 -m evaluation.interpolation_study --figure docs/figures/interpolation_error.png

The point sets are nested (the first 1e3 of the 1e4 points, …) so the table shows how the
estimate settles as the number of samples grows.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from tagcast.renderer import sampling_reference as R
from tagcast.model.lut import default_colour
from evaluation import analytic_phantom as P

STUDY_RULES = ("nearest", "rgba", "snap", "membership")
CLASSES = ("1", "2", ">=3", "all")


def study_table(n_ids: int) -> np.ndarray:
    """(n_ids, 4) LUT colours: row 0 transparent, every object a distinct opaque colour."""
    tab = np.zeros((n_ids, 4))
    for c in range(1, n_ids):
        tab[c] = default_colour(c)
    return tab


def classify(grid: np.ndarray, points: np.ndarray) -> dict[str, np.ndarray]:
    """Per point: the truth, each rule's correctness (bool arrays) and the distinct-corner count."""
    truth = P.label_at(P.voxel_to_mm(points, grid.shape)).astype(np.int64)
    got = R.sample_all(grid, points)
    table = study_table(max(int(grid.max()), int(truth.max()), max(P.OBJECT_NAMES)) + 1)
    colour = R.sample_rgba(grid, points, table)
    correct = {
        "nearest": got["nearest"] == truth,
        "snap": got["snap"] == truth,
        "membership": got["membership"] == truth,
        "rgba": np.all(np.abs(colour - table[truth]) <= 1.0 / 512, axis=1),
    }
    return {"truth": truth, "correct": correct, "n_distinct": got["n_distinct"]}


def _class_masks(n_distinct):
    return {"1": n_distinct == 1, "2": n_distinct == 2, ">=3": n_distinct >= 3,
            "all": np.ones(len(n_distinct), bool)}


def run_study(shape=48, *, supersample: int = 4, n_points=(1_000, 10_000, 100_000, 1_000_000),
              seed: int = 0) -> dict:
    """Measure error rates per rule and cell class for each number of points.

    Returns a JSON-ready dict: ``shape``, ``supersample``, ``spacing_mm``, ``seed``, ``seconds``
    and ``rows`` — one per (n, class) with ``n``, ``cell_class``, ``count`` (points in that
    class) and ``error`` {rule: rate or None when the class is empty}.
    """
    t0 = time.perf_counter()
    grid = P.make_grid(shape, supersample=supersample)
    sizes = sorted(int(n) for n in n_points)
    pts = P.random_points(sizes[-1], grid.shape, seed=seed)
    res = classify(grid, pts)
    rows = []
    for n in sizes:
        masks = _class_masks(res["n_distinct"][:n])
        for cls in CLASSES:
            m = masks[cls]
            cnt = int(m.sum())
            err = {r: (None if cnt == 0 else float(1.0 - res["correct"][r][:n][m].mean()))
                   for r in STUDY_RULES}
            rows.append({"n": n, "cell_class": cls, "count": cnt, "error": err})
    return {"shape": list(grid.shape), "supersample": int(supersample),
            "spacing_mm": list(P.grid_spacing(grid.shape)), "seed": int(seed),
            "rules": list(STUDY_RULES), "rows": rows,
            "seconds": round(time.perf_counter() - t0, 2)}


def _pct(rate):
    return "-" if rate is None else f"{100 * rate:.3f}"


def format_table(result: dict) -> str:
    """A plain-text table: one line per (points, cell class), error in % per rule."""
    head = f"{'points':>9} {'cells':>5} {'count':>8} " + " ".join(f"{r:>11}" for r in result["rules"])
    lines = [f"boundary error vs analytic ground truth — grid {'x'.join(map(str, result['shape']))}, "
             f"majority of {result['supersample']}^3, seed {result['seed']}  (error %)", head,
             "-" * len(head)]
    for row in result["rows"]:
        cells = " ".join(f"{_pct(row['error'][r]):>11}" for r in result["rules"])
        lines.append(f"{row['n']:>9} {row['cell_class']:>5} {row['count']:>8} {cells}")
    lines.append(f"({result['seconds']} s)")
    return "\n".join(lines)


_STYLE = {"nearest": dict(marker="s"), "rgba": dict(marker="^"),
          "snap": dict(marker="o", linestyle="--", markersize=8, fillstyle="none"),
          "membership": dict(marker=".")}


def write_figure(result: dict, path: str) -> str:
    """Error vs number of points, one panel per cell class; returns a message for the user."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return f"figure skipped: matplotlib is not installed (pip install matplotlib), not writing {path}"
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.4), sharey=False)
    for ax, cls in zip(axes, CLASSES):
        rows = [r for r in result["rows"] if r["cell_class"] == cls]
        for rule in result["rules"]:
            xs = [r["n"] for r in rows if r["error"][rule] is not None]
            ys = [100 * r["error"][rule] for r in rows if r["error"][rule] is not None]
            # snap coincides with membership in two-ID cells: dashed, so both stay visible
            ax.plot(xs, ys, label=rule, **_STYLE.get(rule, {}))
        ax.set_xscale("log")
        ax.set_ylim(bottom=0)
        ax.set_title(f"cells with {cls} ID{'s' if cls != '1' else ''}" if cls != "all" else "all cells")
        ax.set_xlabel("sample points")
    axes[0].set_ylabel("classification error (%)")
    axes[-1].legend()
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return f"figure written to {path}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python3 -m evaluation.interpolation_study",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--shape", type=int, default=48, help="grid size per axis (default 48)")
    ap.add_argument("--supersample", type=int, default=4, help="majority over k^3 points per voxel")
    ap.add_argument("--points", default="1e3,1e4,1e5,1e6", help="comma-separated point counts")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="tiny run (24^3, 2^3, 1e3 and 2e4 points)")
    ap.add_argument("--json", action="store_true", help="print one JSON document instead of a table")
    ap.add_argument("--figure", metavar="PATH.png", help="also plot (needs matplotlib)")
    args = ap.parse_args(argv)
    try:
        counts = [int(float(v)) for v in args.points.split(",") if v.strip()]
    except ValueError:
        print(f"interpolation_study: error: --points must be numbers, got {args.points!r}", file=sys.stderr)
        return 2
    if args.quick:
        args.shape, args.supersample, counts = 24, 2, [1_000, 20_000]
    if not counts or min(counts) < 1 or args.shape < 4 or args.supersample < 1:
        print("interpolation_study: error: need --shape >= 4, --supersample >= 1 and positive --points",
              file=sys.stderr)
        return 2
    result = run_study(args.shape, supersample=args.supersample, n_points=counts, seed=args.seed)
    note = write_figure(result, args.figure) if args.figure else None
    if args.json:
        if note:
            result["figure"] = note
        print(json.dumps(result))
    else:
        print(format_table(result))
        if note:
            print(note)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
