"""Reopening yesterday's scene of a big CT: the first picture with its objects, and where the
time and memory go — beside the same scene saved without its segmentation, in the same run.

The case: the big-volume phantom of :mod:`benchmarks.bigvolume_bench` (``--size 1``: the 1 GB
int16 CT of issue 12, 1024 × 734 × 672, and its 4 uint8 labels), the CT converted once to a
multiscale OME-Zarr (``tagcast convert``), then saved twice as a scene (``write_scene``, what
the File tab's Save scene calls): ``noseg.tagcast.json`` (the image alone) and
``seg.tagcast.json`` (+ ``seg.seg.nrrd``: the labels and a seed layer of a few strokes per
object and background dots, as the Edit tab leaves them).  Everything is kept in ``--folder``
and re-used.

Each row runs in a child process (peak RSS = its ``ru_maxrss`` via ``os.wait4``, CPU = its user
+ system seconds): the viewer's path — ``open_scene_file`` (as ``tagcast view X.tagcast.json``
and the File tab), ``show_scene``, the first frame on the headless UI (EGL) — and inside the
child each stage's CPU seconds, wall seconds, calls and the peak RSS reached when it ended
(the functions wrapped where the tree has them; inclusive: the decompression is inside the
``.seg.nrrd`` read).  A ``save`` row writes the segmentation scene again from the loaded
level-0 image (the save after a refinement to level 0): CPU, and the RSS the save adds above
what the loaded image and labels already hold.

Every row starts with an empty pyramid cache (``TAGCAST_PYRAMID_CACHE``: the label histogram of
a file is kept there, so a second open would not count it) — but ``--reopen``'s: the
segmentation scene opened once unmeasured, then again in the cache that open left (what a tree
keeps for a reopen — the label histogram; the label levels, :mod:`tagcast.scene_levels` — is
used).  Before the rows each tree opens a tiny scene once (numba kernels, shader caches: an exported
tree compiles its own).  ``--before-commit C`` (or ``--before DIR``, a tree whose ``tagcast`` package is importable from
DIR) runs the same rows with that tree too, alternating, and prints the ratios (after / before)
of the same run.

    python3 -m benchmarks.scene_open_bench --folder /tmp/segopen --size 1 --before-commit fc1a926
    python3 -m benchmarks.scene_open_bench --quick          # 0.02 GB in a temporary folder
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from benchmarks.bigvolume_bench import _headless_env, generate, measure

#: stages timed inside the open child: (label, module, attribute); a missing one is skipped
STAGES = (
    ("manifest check (SHA-256 of the .seg.nrrd)", "tagcast.scene_file", "file_sha256"),
    ("image: coarse level read", "tagcast.io", "load_volume"),
    ("segmentation: load_labels (all below)", "tagcast.io", "load_labels"),
    (".seg.nrrd read (header, voxels, layers)", "tagcast.io.seg_nrrd", "read"),
    ("  decompression (pynrrd nrrd.read)", "nrrd", "read"),
    ("  decompression (streamed read)", "tagcast.io.seg_nrrd", "read_voxels"),
    ("  seed layer", "tagcast.io.seg_nrrd", "_seeds_from_layers"),
    ("  label checks (merge, extents, overlaps)", "tagcast.io.seg_nrrd", "merge_layers"),
    ("label histogram", "tagcast.io.load", "_label_histogram"),
    ("compaction + value table", "tagcast.io.load", "labels_from_array"),
    ("labels to the pyramid levels", "tagcast.scene_open", "_labels_at_level"),
    ("stored label levels read", "tagcast.scene_levels", "load_level"),
    ("label levels kept for the next open", "tagcast.scene_levels", "store_level"),
    ("show_scene (state, LUT, seeds)", "tagcast.viewer.actions.scene_file", "show_scene"),
)

_OPEN_CHILD = r"""
import functools, importlib, json, resource, sys, time
stages = json.loads(sys.argv[2])
found = {}

def wrap(label, mod, attr):
    try:
        m = importlib.import_module(mod)
    except ImportError:
        return
    fn = getattr(m, attr, None)
    if fn is None:
        return
    rec = found.setdefault(label, {"calls": 0, "cpu_s": 0.0, "wall_s": 0.0})

    @functools.wraps(fn)
    def timed(*a, **k):
        c, w = time.process_time(), time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            rec["calls"] += 1
            rec["cpu_s"] += time.process_time() - c
            rec["wall_s"] += time.perf_counter() - w
            rec["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    setattr(m, attr, timed)

from tagcast.model.state import ViewerState
from tagcast.viewer.headless_ui import HeadlessUI
from tagcast.viewer.actions import scene_file as actions
for label, mod, attr in stages:
    wrap(label, mod, attr)
rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
c0, w0 = time.process_time(), time.perf_counter()
from tagcast.scene_file import open_scene_file
st = ViewerState()
opened, scene = open_scene_file(sys.argv[1])
actions.show_scene(st, opened, scene)
ui = HeadlessUI(st, (960, 640))
c1, w1 = time.process_time(), time.perf_counter()
ui.frame()
c2, w2 = time.process_time(), time.perf_counter()
found["first frame (uploads, draw)"] = {"calls": 1, "cpu_s": c2 - c1, "wall_s": w2 - w1,
    "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
labels = st.labels
seeds = getattr(st.editor, "seeds", None)
out = {"first_picture_cpu_s": round(c2 - c0, 2), "first_picture_wall_s": round(w2 - w0, 2),
       "rss_after_imports_mb": round(rss0), "shape": list(st.volume.data.shape),
       "objects": 0 if labels is None else len(st.object_values()),
       "seed_voxels": 0 if seeds is None else int((seeds > 0).sum() + (seeds < 0).sum()),
       "status": st.status, "error": st.error,
       "stages": {k: {kk: round(vv, 3) if isinstance(vv, float) else vv for kk, vv in v.items()}
                  for k, v in found.items()}}
ui.release()
print("RESULT " + json.dumps(out))
"""

_SAVE_CHILD = r"""
import json, resource, sys, time
import numpy as np
from tagcast.io import load_labels, load_volume
from tagcast.scene_file import write_scene
from benchmarks.scene_open_bench import bench_seeds, bench_lut
zarr, labels_file, out = sys.argv[1:4]
vol = load_volume(zarr)
labels = load_labels(labels_file, like=vol)
seeds = bench_seeds(labels.ids.shape)
rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
c0, w0 = time.process_time(), time.perf_counter()
write_scene(out, volume=vol, labels=labels, lut=bench_lut(), seeds=seeds, force=True)
c1, w1 = time.process_time(), time.perf_counter()
rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print("RESULT " + json.dumps({"save_cpu_s": round(c1 - c0, 2), "save_wall_s": round(w1 - w0, 2),
      "rss_before_save_mb": round(rss0), "save_adds_mb": round(rss1 - rss0),
      "label_map_mb": round(labels.ids.nbytes / 2 ** 20)}))
"""


def bench_seeds(shape):
    """The seed layer a user leaves (int16, the viewer's): per object of the phantom a few short
    strokes (discs of radius 3 in an axial slice) and background dots, deterministic."""
    import numpy as np

    seeds = np.zeros(shape, np.int16)
    nx, ny, nz = shape
    r = 3
    disc = [(dx, dy) for dx in range(-r, r + 1) for dy in range(-r, r + 1) if dx * dx + dy * dy <= r * r]
    # (value, fractional x, y) inside body 1 / bone 2 (spine) / liver 3 of the phantom
    marks = [(1, 0.5, 0.3), (1, 0.35, 0.6), (2, 0.5, 0.29), (3, 0.67, 0.52), (3, 0.7, 0.5),
             (-1, 0.03, 0.03), (-1, 0.97, 0.97), (-1, 0.03, 0.97)]
    for k, (v, fx, fy) in enumerate(marks):
        for fz in (0.3, 0.45, 0.6):
            cx, cy, cz = int(fx * nx), int(fy * ny), int(fz * nz)
            for dx, dy in disc:
                x, y = min(max(cx + dx, 0), nx - 1), min(max(cy + dy, 0), ny - 1)
                seeds[x, y, cz] = v
    return seeds


def bench_lut():
    from benchmarks.bigvolume_bench import LABEL_NAMES
    from tagcast.model.lut import LookupTable

    return LookupTable.for_values(sorted(LABEL_NAMES), LABEL_NAMES)


def prepare(folder: Path, size_gb: float) -> dict:
    """The CT (NIfTI → OME-Zarr, once), its labels and the two scenes, in ``folder``."""
    ct, labels = generate(folder, size_gb)
    zarr = folder / (ct.name[:-4] + ".ome.zarr")
    py = sys.executable
    if not zarr.exists():
        r = measure([py, "-m", "tagcast.cli.main", "convert", str(ct), "-o", str(zarr)])
        if r["rc"] != 0:
            raise SystemExit(f"convert failed: {r['stderr'][-500:]}")
    scenes = {"noseg": folder / "noseg.tagcast.json", "seg": folder / "seg.tagcast.json"}
    if not all(p.exists() for p in scenes.values()):
        code = ("import sys; from tagcast.io import load_volume; from tagcast.scene_file import write_scene\n"
                "vol = load_volume(sys.argv[1]); write_scene(sys.argv[2], volume=vol, force=True)\n")
        subprocess.run([py, "-c", code, str(zarr), str(scenes["noseg"])], check=True)
        r = measure([py, "-c", _SAVE_CHILD, str(zarr), str(labels), str(scenes["seg"])])
        if r["rc"] != 0:
            raise SystemExit(f"saving the scene failed: {r['stderr'][-800:]}")
    return {"ct": ct, "labels": labels, "zarr": zarr, **scenes}


def _result(r: dict) -> dict:
    line = next((ln for ln in r["stdout"].splitlines() if ln.startswith("RESULT ")), None)
    if r["rc"] != 0 or line is None:
        return {"failed": r["stderr"][-600:] or r["stdout"][-600:], **r}
    out = json.loads(line[len("RESULT "):])
    out.update(wall_s=r["wall_s"], cpu_s=r["cpu_s"], peak_rss_mb=r["peak_rss_mb"])
    return out


def _env(tree: str | None) -> dict:
    env = _headless_env()
    repo = str(Path(__file__).resolve().parents[1])   # benchmarks importable in the child
    env["PYTHONPATH"] = os.pathsep.join([p for p in (tree, repo, env.get("PYTHONPATH")) if p])
    return env


def open_row(scene: Path, tree: str | None, *, reopen: bool = False) -> dict:
    """One open of ``scene`` in a child, the pyramid cache cold — or, with ``reopen``, warm
    from one open of the same scene before it in the same cache (not measured): what the
    tree keeps there for a reopen (the label histogram; the label levels) is used."""
    cmd = [sys.executable, "-c", _OPEN_CHILD, str(scene), json.dumps(STAGES)]
    with tempfile.TemporaryDirectory() as cache:   # the pyramid cache cold for every row (the
        env = dict(_env(tree), TAGCAST_PYRAMID_CACHE=cache)   # label histogram is kept there)
        if reopen:
            first = _result(measure(cmd, env=env))
            if "failed" in first:
                return first
        return _result(measure(cmd, env=env))


def save_row(files: dict, tree: str | None) -> dict:
    out = files["seg"].with_name("resaved.tagcast.json")
    cmd = [sys.executable, "-c", _SAVE_CHILD, str(files["zarr"]), str(files["labels"]), str(out)]
    return _result(measure(cmd, env=_env(tree)))


def export_tree(commit: str, folder: Path) -> str:
    """``commit``'s package as an importable ``tagcast`` in ``folder`` (git archive)."""
    repo = Path(__file__).resolve().parents[1]
    pkg = folder / "tagcast"
    if not pkg.exists():
        folder.mkdir(parents=True, exist_ok=True)
        for src, dst in (("app", pkg), ("segmentation", pkg / "segmentation"),
                         ("shaders", pkg / "shaders"), ("assets", pkg / "assets")):
            dst.mkdir(parents=True, exist_ok=True)
            archive = subprocess.run(["git", "-C", str(repo), "archive", commit, src],
                                     check=True, capture_output=True).stdout
            subprocess.run(["tar", "-x", "-C", str(dst), "--strip-components=1"], input=archive,
                           check=True)
    return str(folder)


def _print_open(name: str, row: dict) -> None:
    if "failed" in row:
        print(f"{name}: FAILED {row['failed']}")
        return
    print(f"{name}: first picture {row['first_picture_cpu_s']} CPU s / {row['first_picture_wall_s']} "
          f"wall s in the child (process: {row['cpu_s']} CPU s, {row['wall_s']} wall s, peak RSS "
          f"{row['peak_rss_mb']:.0f} MB); shown {row['shape']}, {row['objects']} objects, "
          f"{row['seed_voxels']} seed voxels")
    for label, s in row["stages"].items():
        print(f"    {label:<46} {s['calls']:>2}×  {s['cpu_s']:7.2f} CPU s  {s['wall_s']:7.2f} wall s"
              f"  peak RSS so far {s.get('peak_rss_mb', 0):6.0f} MB")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--folder", default="/tmp/segopen")
    ap.add_argument("--size", type=float, default=1.0, help="GB of int16 CT (default 1)")
    ap.add_argument("--quick", action="store_true", help="0.02 GB in a temporary folder")
    ap.add_argument("--rounds", type=int, default=1, help="rounds of the rows, alternating trees")
    ap.add_argument("--before", default=None, metavar="DIR")
    ap.add_argument("--before-commit", default=None, metavar="COMMIT")
    ap.add_argument("--no-save", action="store_true", help="leave out the save row")
    ap.add_argument("--reopen", action="store_true",
                    help="add a row: the segmentation scene opened again in the cache its first "
                         "open left (yesterday's scene reopened)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    tmp = tempfile.TemporaryDirectory() if args.quick else None
    folder = Path(tmp.name) if tmp else Path(args.folder)
    size = 0.02 if args.quick else args.size
    before = args.before
    if args.before_commit:
        before = export_tree(args.before_commit, folder / f"tree_{args.before_commit}")
    files = prepare(folder, size)
    warm = prepare(folder / "warm", 0.002)   # compiled kernels and shader caches, per tree
    trees = [("this tree", None)] + ([("before", before)] if before else [])
    for _, tree in trees:
        open_row(warm["seg"], tree)
    runs = []
    for k in range(args.rounds):
        for name, tree in (trees if k % 2 == 0 else trees[::-1]):
            rows = {"tree": name, "round": k}
            for scene in ("noseg", "seg"):
                rows[scene] = open_row(files[scene], tree)
                _print_open(f"[{name}, round {k}] open {scene}", rows[scene])
            if args.reopen:
                rows["reopen"] = open_row(files["seg"], tree, reopen=True)
                _print_open(f"[{name}, round {k}] reopen seg (cache warm)", rows["reopen"])
            if not args.no_save:
                rows["save"] = save_row(files, tree)
                print(f"[{name}, round {k}] save: {json.dumps(rows['save'])[:600]}")
            runs.append(rows)
    _print_summary(runs)
    if args.json:
        Path(args.json).write_text(json.dumps(runs, indent=2, default=str))
    if tmp:
        tmp.cleanup()
    return 0


def _print_summary(runs) -> None:
    """Per tree the range over rounds (lowest–highest) of each figure, and the ratios of the
    medians (this tree ÷ before)."""
    by = {}
    for r in runs:
        by.setdefault(r["tree"], []).append(r)
    keys = [("noseg", "cpu_s"), ("noseg", "peak_rss_mb"), ("seg", "cpu_s"), ("seg", "peak_rss_mb"),
            ("seg", "first_picture_cpu_s"), ("reopen", "cpu_s"), ("reopen", "peak_rss_mb"),
            ("reopen", "first_picture_cpu_s"), ("save", "save_cpu_s"), ("save", "save_adds_mb")]
    print("\nsummary (lowest–highest over rounds; process CPU s, peak RSS MB):")
    med = {}
    for tree, rs in by.items():
        parts, med[tree] = [], {}
        for key, fld in keys:
            vals = sorted(r[key][fld] for r in rs if key in r and fld in r[key])
            if not vals:
                continue
            med[tree][f"{key} {fld}"] = float(np.median(vals))
            parts.append(f"{key} {fld} {vals[0]}–{vals[-1]}")
        print(f"  {tree}: " + ", ".join(parts))
    if "before" in med:
        a, b = med["this tree"], med["before"]
        print("  this tree ÷ before (medians): " + ", ".join(f"{k} {a[k] / b[k]:.2f}" for k in a
                                                           if b.get(k)))


if __name__ == "__main__":
    sys.exit(main())
