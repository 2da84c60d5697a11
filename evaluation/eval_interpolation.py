"""Interpolation study figure (the paper's Fig. 28 with a classification metric).

A thin wrapper around the boundary-error study of :mod:`evaluation.interpolation_study` (its
analytic 7-object phantom, downsampled by majority; random points classified by ``nearest``,
``rgba``, ``snap`` and ``membership`` and compared with the phantom's exact label): it runs the
study and writes ``interpolation_error.png`` with its own plotting code, one panel per cell class
(1, 2, ≥3 distinct corner IDs, all), and prints the table the figure shows.

    python3 -m evaluation.eval_interpolation            # 48³ grid, 4³ supersampling, 1e3…1e6 points
    python3 -m evaluation.eval_interpolation --quick    # 24³, 2³, 1e3 and 2e4 points
"""

from __future__ import annotations

import sys

from evaluation import figures as F


def run(quick: bool, out_dir: str) -> dict:
    from evaluation import interpolation_study as S

    if quick:
        res = S.run_study(24, supersample=2, n_points=(1_000, 20_000))
    else:
        res = S.run_study(48, supersample=4, n_points=(1_000, 10_000, 100_000, 1_000_000))
    print(S.format_table(res))
    res["figure"] = str(plot(res, f"{out_dir}/interpolation_error.png"))
    print(f"figure: {res['figure']}")
    return res


def plot(res: dict, path: str):
    """Error (%) vs sample points, one panel per cell class; log x axis."""
    plt = F.pyplot()
    classes = ("2", ">=3", "all")
    titles = {"2": "cells with 2 object IDs", ">=3": "cells with ≥3 object IDs", "all": "all cells"}
    fig, axes = plt.subplots(1, len(classes), figsize=(10, 3.3))
    for ax, cls in zip(axes, classes):
        rows = [r for r in res["rows"] if r["cell_class"] == cls]
        for rule in res["rules"]:
            pts = [(r["n"], 100 * r["error"][rule]) for r in rows if r["error"][rule] is not None]
            if pts:
                ax.plot(*zip(*pts), marker="o", label=rule)
        count = rows[-1]["count"] if rows else 0
        ax.set_xscale("log")
        ax.set_title(f"{titles[cls]} ({count} of the points)")
        ax.set_xlabel("random sample points")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("wrong object (%)")
    axes[-1].legend(fontsize=7)
    fig.suptitle(f"Classification error vs analytic ground truth — grid {'×'.join(map(str, res['shape']))}, "
                 f"majority of {res['supersample']}³ per voxel\n(in 1-ID cells every rule gives the same answer; its error is the downsampling's)")
    fig.tight_layout()
    return F.save_png(fig, path, dpi=110)


def main(argv=None) -> int:
    args = F.parser("eval_interpolation", __doc__).parse_args(argv)
    return F.timed_main(args, lambda: run(args.quick, args.out), key="seconds_total")


if __name__ == "__main__":
    sys.exit(main())
