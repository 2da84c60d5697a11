"""What the progress reporting of a pyramid-level build costs: the same cold build without a
progress hook (the reference) and with the CLI's hook (``StderrProgress``), in the same run.

A big single-resolution pair over the GPU budget is downsampled to the finest level that fits
(``tagcast.model.pyramid.fit_to_budget``); since issue 12 every slab of that build reports to
the hook (``building level L of FILE NN %``) and can be cancelled there.  Each row is one child
process that reads the pair, then builds its levels into a fresh, empty pyramid cache (cold,
and the labels' histogram is not cached either);
rows alternate without / with the hook.  CPU is that child's user + system seconds of the build
alone; peak RSS the child's ``ru_maxrss``.  The last line is the cost of one report, timed alone.

    python3 -m benchmarks.pyramid_progress_bench --ct /tmp/tagcast_bigvol/ct_1024x734x672.nii \\
        --labels /tmp/tagcast_bigvol/ct_1024x734x672_labels.nii --gpu-budget 300
    python3 -m benchmarks.pyramid_progress_bench --quick      # a generated 160³ pair (smoke run)

The big pairs are the ones ``python3 -m benchmarks.bigvolume_bench`` leaves in its ``--folder``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_CHILD = r"""
import io, json, resource, sys, tempfile, time
from tagcast.io import load_labels, load_volume
from tagcast.progress import StderrProgress, reporting
from tagcast.io.pyramid_cache import PyramidCache
from tagcast.model.pyramid import fit_to_budget

mode, ct, seg, budget_mb, scratch = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4]), sys.argv[5]
calls = [0]
show = StderrProgress(io.StringIO())      # the CLI's hook, writing where nobody reads


def hook(path, done, total):
    calls[0] += 1
    show(path, done, total)


vol = load_volume(ct)
lab = load_labels(seg, like=vol) if seg != "-" else None
with tempfile.TemporaryDirectory(dir=scratch) as root:
    cache = PyramidCache(root, max_bytes=64 << 30)          # empty: the build is cold
    r0, w0 = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
    with reporting(hook if mode == "with" else None):
        _, _, info = fit_to_budget(vol, lab, budget_bytes=int(budget_mb * 2 ** 20),
                                   normals=lab is not None, cache=cache)
    r1, w1 = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
print(json.dumps({"mode": mode, "level": info["level"], "wall_s": w1 - w0,
                  "cpu_s": (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime),
                  "reports": calls[0], "peak_mb": r1.ru_maxrss / 1024}))
"""


def _quick_pair(folder: Path) -> tuple[Path, Path]:
    """A 160³ int16 CT and its uint8 labels, dated back so that the cache keys them."""
    import nibabel as nib
    import numpy as np

    x, y, z = np.mgrid[:160, :160, :160]
    lab = ((x - 80) ** 2 + (y - 80) ** 2 + (z - 80) ** 2 < 60 ** 2).astype(np.uint8)
    lab[70:90, 70:90, :] = 2
    ct = (lab.astype(np.int16) * 300 - 500 + (x % 11)).astype(np.int16)
    paths = []
    for name, arr in (("ct.nii", ct), ("seg.nii", lab)):
        img = nib.Nifti1Image(arr, np.eye(4))
        img.set_sform(np.eye(4), code=1)
        nib.save(img, str(folder / name))
        old = time.time() - 60
        os.utime(folder / name, (old, old))
        paths.append(folder / name)
    return paths[0], paths[1]


def _row(mode: str, ct, seg, budget_mb: float, scratch: str) -> dict:
    repo = Path(__file__).resolve().parents[1]
    # every row cold: the labels' histogram, which loading caches too, goes to a fresh folder
    env = dict(os.environ, TAGCAST_PYRAMID_CACHE=tempfile.mkdtemp(dir=scratch))
    out = subprocess.run([sys.executable, "-c", _CHILD, mode, str(ct), str(seg or "-"), str(budget_mb),
                          scratch], cwd=repo, env=env, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise SystemExit(f"pyramid_progress_bench: error: the {mode} row failed: {out.stderr.strip()[-400:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _report_cost(n: int = 100_000) -> float:
    """CPU microseconds of one slab report through the CLI's hook."""
    import io

    from tagcast.progress import StderrProgress, reporting
    from tagcast.model.pyramid import BuildProgress

    with reporting(StderrProgress(io.StringIO())):
        report = BuildProgress("/tmp/x.nii", 1, 1 << 62)
        t = time.process_time()
        for _ in range(n):
            report(1)
        return (time.process_time() - t) / n * 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python3 -m benchmarks.pyramid_progress_bench",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--ct", type=Path, help="a big single-resolution volume (NIfTI, …)")
    ap.add_argument("--labels", type=Path, help="its labels (optional)")
    ap.add_argument("--gpu-budget", type=float, default=300.0, help="MB (default 300)")
    ap.add_argument("--runs", type=int, default=2, help="rows of each kind (default 2)")
    ap.add_argument("--quick", action="store_true", help="a generated 160³ pair, budget 2 MB")
    ap.add_argument("--json", type=Path, help="also write the rows here")
    args = ap.parse_args(argv)
    if args.json:                       # a bad output path fails now, not after the runs
        from tagcast.atomic import check_writable

        check_writable(args.json, force=True, what="--json")
    with tempfile.TemporaryDirectory(prefix="tagcast-progress-bench-") as scratch:
        if args.quick:
            ct, seg = _quick_pair(Path(scratch))
            budget = 2.0
        elif args.ct is None:
            ap.error("give --ct FILE (and --labels), or --quick")
        else:
            ct, seg, budget = args.ct, args.labels, args.gpu_budget
        rows = [_row(mode, ct, seg, budget, scratch)
                for _ in range(max(1, args.runs)) for mode in ("without", "with")]
    print(f"cold pyramid build of {Path(ct).name} (+ {Path(seg).name if seg else 'no labels'}), "
          f"--gpu-budget {budget:g} → level {rows[0]['level']}")
    print(f"{'row':<34}{'CPU s':>8}{'wall s':>8}{'reports':>9}{'peak MB':>9}")
    for r in rows:
        name = "reference: no progress hook" if r["mode"] == "without" else "with the CLI's progress hook"
        print(f"{name:<34}{r['cpu_s']:>8.2f}{r['wall_s']:>8.2f}{r['reports']:>9}{r['peak_mb']:>9.0f}")
    cpu = {m: sum(r["cpu_s"] for r in rows if r["mode"] == m) for m in ("without", "with")}
    reports = max(r["reports"] for r in rows)
    each = _report_cost()
    print(f"CPU with / without: {cpu['with'] / cpu['without']:.3f}")
    print(f"one report: {each:.2f} µs CPU; {reports} reports = {reports * each / 1e3:.2f} ms, "
          f"{100 * reports * each / 1e6 / (cpu['without'] / args.runs):.4f} % of the build")
    if args.json:
        from tagcast.atomic import atomic_write_text

        atomic_write_text(args.json, json.dumps({"rows": rows, "report_us": each}, indent=1), force=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
