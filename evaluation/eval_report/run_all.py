"""Run the six evaluation scripts into a run folder that ``build.py`` turns into docs/evaluation.md.

    python3 -m evaluation.eval_report.run_all RUN [--only NAME ...]

Figures go to docs/figures/ (each script's default); each script's stdout goes to
``RUN/<name>.log`` followed by a line ``<name> <seconds> s``, and its JSON to ``RUN/<name>.json``.
"""
import argparse
import subprocess
import sys
import time
from pathlib import Path

SCRIPTS = ("eval_raycast_vs_tagged", "eval_interpolation", "eval_colour_bands",
           "eval_segmentation_figures", "eval_performance_plots", "eval_screenshots")
REPO = Path(__file__).resolve().parents[2]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--only", nargs="+", choices=SCRIPTS, default=SCRIPTS)
    args = ap.parse_args(argv)
    args.run.mkdir(parents=True, exist_ok=True)
    for name in args.only:
        t0 = time.perf_counter()
        res = subprocess.run([sys.executable, "-m", f"evaluation.{name}", "--json",
                              str(args.run / f"{name}.json")], cwd=REPO, capture_output=True, text=True)
        if res.returncode:
            sys.stderr.write(f"{name} failed ({res.returncode}):\n{res.stderr}")
            return res.returncode
        (args.run / f"{name}.log").write_text(res.stdout + f"{name} {time.perf_counter() - t0:.2f} s\n")
        print(f"{name}: {time.perf_counter() - t0:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
