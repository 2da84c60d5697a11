"""Big volumes: first-picture time and peak RSS of ``tagcast render`` / ``tagcast info``, beside
a plain full read of the same files in the same run.

The inputs are generated deterministically (no randomness beyond a fixed seed, same bytes every
run): an int16 CT-like volume (body ellipsoid, a spine and ribs of "bone", organs, a thin vessel)
as uncompressed NIfTI, and its uint8 labels (0.5 × the CT's bytes).  Sizes: 0.25, 1 and 4 GB of
CT (1 GB is the issue's 1024 × 734 × 672).  Each measured command runs in a child process;
peak RSS is that child's ``ru_maxrss`` (``os.wait4``), time is wall clock from launch to exit.
The reference is a child that reads both files completely into numpy arrays (``np.fromfile``
of the voxel bytes) — what any viewer must at least do to show every voxel.

    python3 -m benchmarks.bigvolume_bench --sizes 1 --folder /tmp/bigvol      # the 1 GB table
    python3 -m benchmarks.bigvolume_bench --sizes 0.02 --folder /tmp/bv_smoke  # a smoke run

    python3 -m benchmarks.bigvolume_bench --sizes 4 --only OME-Zarr   # the 4 GB OME-Zarr rows

    # issue 19: a real CT stored LPS/LAS/oblique, C/F order, 4/300 labels, NIfTI/NRRD/OME-Zarr
    python3 -m benchmarks.bigvolume_bench --matrix all --sizes 0.1 --folder /tmp/bv_matrix
    python3 -m benchmarks.bigvolume_bench --matrix LPS-F-4-nifti,LPS-C-4-nifti --sizes 1

Generated files are kept in ``--folder`` (re-used when present, 1.5× the size on disk; the 4 GB
case also converts to an OME-Zarr once: minutes, ~8 GB of disk in all).
Targets (issue 12) for 1 GB NIfTI + 0.5 GB labels: first picture ≤ 3 × plain read + 5 s; peak
RSS ≤ 1.2 × data + 0.5 GB.  For the 4 GB OME-Zarr with labels: ``render`` peak RSS ≤ 2 GB with
the default budget; the viewer's first (coarse) frame ≤ 5 s after launch (``view --frames 1
--stats``: ``first_frame_since_launch_s``, headless EGL).  A further viewer row draws frames
until the coarse-first refinement reaches the finest level that fits the budget and prints when
that happened and the frame times meanwhile.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

#: the issue's 1 GB CT grid; other sizes scale every axis by (size / 1 GB)^(1/3)
BASE_SHAPE = (1024, 734, 672)
LABEL_NAMES = {1: "body", 2: "bone", 3: "liver", 4: "vessel"}


def shape_for(size_gb: float) -> tuple[int, int, int]:
    """Grid of an int16 volume of about ``size_gb`` GB (the 1 GB grid scaled isotropically)."""
    base_bytes = 2 * np.prod(BASE_SHAPE, dtype=np.int64)
    f = (size_gb * 1e9 / base_bytes) ** (1 / 3) if size_gb != 1 else 1.0
    return tuple(max(int(round(n * f)), 8) for n in BASE_SHAPE)


def _slab(shape, z0: int, z1: int, seed: int = 12):
    """CT values (int16) and labels (uint8) of slices z0:z1 of the phantom (x, y, z order)."""
    nx, ny, nz = shape
    x = ((np.arange(nx, dtype=np.float32) + 0.5) / nx * 2 - 1)[:, None, None]
    y = ((np.arange(ny, dtype=np.float32) + 0.5) / ny * 2 - 1)[None, :, None]
    z = ((np.arange(z0, z1, dtype=np.float32) + 0.5) / nz * 2 - 1)[None, None, :]
    body = (x / 0.85) ** 2 + (y / 0.65) ** 2 <= 1.0
    spine = (x / 0.09) ** 2 + ((y + 0.42) / 0.09) ** 2 <= 1.0
    ribs = np.abs(np.sqrt((x / 0.78) ** 2 + (y / 0.58) ** 2) - 0.93) < 0.025
    ribs = ribs & (np.cos(z * 40.0) > 0.3)
    liver = ((x - 0.35) / 0.3) ** 2 + ((y - 0.05) / 0.25) ** 2 + ((z + 0.2) / 0.45) ** 2 <= 1.0
    # a vessel about 1.5 voxels across: thin objects must survive the pyramid
    r_vessel = 1.5 / nx
    vessel = (x + 0.3 + 0.1 * z) ** 2 + (y - 0.1) ** 2 <= r_vessel ** 2 * 4
    labels = np.zeros((nx, ny, z1 - z0), np.uint8)
    labels[np.broadcast_to(body, labels.shape)] = 1
    labels[np.broadcast_to(liver, labels.shape) & (labels == 1)] = 3
    labels[np.broadcast_to(spine | ribs, labels.shape) & (labels > 0)] = 2
    labels[np.broadcast_to(vessel, labels.shape) & (labels > 0)] = 4
    hu = np.array([-1000, 40, 700, 60, 200], np.int16)[labels]
    rng = np.random.default_rng(seed * 100003 + z0)
    hu += rng.integers(-20, 21, size=hu.shape, dtype=np.int16)
    return hu, labels


def _nifti_header(shape, dtype, spacing=(0.8, 0.8, 1.0)):
    import nibabel as nib

    hdr = nib.Nifti1Header()
    hdr.set_data_shape(shape)
    hdr.set_data_dtype(dtype)
    hdr.set_zooms(spacing)
    aff = np.diag(list(spacing) + [1.0])
    aff[:3, 3] = [-s * n / 2 for s, n in zip(spacing, shape)]
    hdr.set_sform(aff, code=1)
    hdr.set_qform(aff, code=1)
    hdr.set_xyzt_units("mm")
    hdr["vox_offset"] = 352
    return hdr


def generate(folder: Path, size_gb: float) -> tuple[Path, Path]:
    """(ct.nii, labels.nii) of about ``size_gb`` GB in ``folder``; re-used when already there."""
    folder.mkdir(parents=True, exist_ok=True)
    shape = shape_for(size_gb)
    tag = "x".join(str(n) for n in shape)
    ct, seg = folder / f"ct_{tag}.nii", folder / f"ct_{tag}_labels.nii"
    if ct.exists() and seg.exists():
        return ct, seg
    hdr_ct, hdr_seg = np.int16, np.uint8
    ct_tmp = ct.with_name(ct.name + ".part")
    seg_tmp = seg.with_name(seg.name + ".part")
    for p, dt in ((ct_tmp, hdr_ct), (seg_tmp, hdr_seg)):
        hdr = _nifti_header(shape, dt)
        with open(p, "wb") as fh:
            fh.write(hdr.binaryblock)
            fh.write(b"\0" * (352 - len(hdr.binaryblock)))
    mm_ct = np.memmap(ct_tmp, dtype=np.int16, mode="r+", offset=352, shape=shape, order="F")
    mm_seg = np.memmap(seg_tmp, dtype=np.uint8, mode="r+", offset=352, shape=shape, order="F")
    step = 16
    for z0 in range(0, shape[2], step):
        z1 = min(z0 + step, shape[2])
        hu, lab = _slab(shape, z0, z1)
        mm_ct[:, :, z0:z1] = hu
        mm_seg[:, :, z0:z1] = lab
    mm_ct.flush()
    mm_seg.flush()
    del mm_ct, mm_seg
    os.replace(ct_tmp, ct)
    os.replace(seg_tmp, seg)
    return ct, seg


# ---- measuring child processes --------------------------------------------------------------
_PLAIN_READ = """
import sys, numpy as np
total = 0
for p in sys.argv[1:]:
    a = np.fromfile(p, dtype=np.uint8, offset=352)
    total += int(a[::4096].sum())
    globals().setdefault('keep', []).append(a)   # hold both, like a viewer would
print(total)
"""


#: the viewer opened headless on an OME-Zarr, frames drawn until the coarse-first refinement is
#: done (or 600 s): when the first frame and the refined one came, frame times meanwhile
_REFINE = """
import json, sys, time
import numpy as np
from tagcast.model.state import ViewerState
from tagcast.scene_open import open_scene
from tagcast.viewer.actions import scene
from tagcast.viewer.headless_ui import HeadlessUI
from tagcast.viewer.host import seconds_since_launch

opened = open_scene(sys.argv[1], budget_mb=None if sys.argv[2] == "-" else float(sys.argv[2]))
st = ViewerState()
scene.show_opened(st, opened)
ui = HeadlessUI(st, (1280, 800))
ref = opened.refinement
ui.frame()
first = seconds_since_launch()
walls, t0 = [], time.perf_counter()
while ref is not None and ref.active and time.perf_counter() - t0 < 600:
    a = time.perf_counter()
    ui.frame()
    walls.append(time.perf_counter() - a)
print(json.dumps({"first_frame_s": first, "refined_s": seconds_since_launch(), "frames": len(walls),
                  "median_frame_ms": round(1000 * float(np.median(walls)), 1) if walls else None,
                  "max_frame_ms": round(1000 * max(walls), 1) if walls else None,
                  "indicator": ui.frame_ui.refinement_text, "error": st.error,
                  "gpu_mb": round(ui.frame_ui.renderer.textures.gpu_bytes() / 2 ** 20, 1)}))
ui.release()
"""


def _headless_env() -> dict:
    """The environment without a display: the viewer draws headless on EGL."""
    env = dict(os.environ)
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)
    return env


def measure(cmd: list[str], *, env=None) -> dict:
    """Run ``cmd``; wall seconds, CPU seconds (user+sys) and peak RSS (MB) of that child."""
    import tempfile

    # output goes to files, not pipes: a child that writes more than a pipe holds (a progress
    # bar, a profile) would block while we wait for it
    with tempfile.TemporaryFile() as fo, tempfile.TemporaryFile() as fe:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=fo, stderr=fe, env=env)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        fo.seek(0)
        fe.seek(0)
        out = fo.read().decode(errors="replace")
        err = fe.read().decode(errors="replace")
    proc.returncode = os.waitstatus_to_exitcode(status)
    return {"wall_s": round(wall, 2), "cpu_s": round(usage.ru_utime + usage.ru_stime, 2),
            "peak_rss_mb": round(usage.ru_maxrss / 1024, 1), "rc": proc.returncode,
            "stdout": out[-2000:], "stderr": err[-2000:]}


def _viewer_figures(r: dict, stats: Path | None) -> dict:
    """The viewer rows' own figures: first frame since launch (and refinement) in one line."""
    try:
        if stats is not None:
            d = json.loads(Path(stats).read_text())
            return {"first_frame_s": d.get("first_frame_since_launch_s"),
                    "viewer": f"first frame {d.get('first_frame_since_launch_s')} s after launch "
                              f"(target ≤ 5 s); indicator: {d.get('refinement')}"}
        d = json.loads(r["stdout"].strip().splitlines()[-1])
    except (OSError, ValueError, IndexError):
        return {}
    return {"refine": d, "viewer": (
        f"first frame {d['first_frame_s']} s, refined {d['refined_s']} s after launch; "
        f"{d['frames']} frames meanwhile, median {d['median_frame_ms']} ms, max {d['max_frame_ms']} ms; "
        f"GPU textures {d['gpu_mb']} MB; indicator: {d['indicator']}; error: {d['error']}")}


def run_size(folder: Path, size_gb: float, *, render_size: str, extra: list[str],
             with_zarr: bool = True, with_view: bool = True, only=(), coarse_budget: float = 300.0,
             out=sys.stdout) -> dict:
    """Generate (or reuse) one size and measure plain read, info and render on it."""
    t0 = time.perf_counter()
    # generated in a child: a child's ru_maxrss includes its parent's peak RSS at fork (Linux
    # carries the memory high-water mark across fork + exec), so the bench itself stays small
    subprocess.run([sys.executable, "-c", "import sys; from pathlib import Path; "
                    "from benchmarks.bigvolume_bench import generate; "
                    "generate(Path(sys.argv[1]), float(sys.argv[2]))", str(folder), str(size_gb)],
                   check=True)
    ct, seg = generate(folder, size_gb)   # the files exist now: just their names
    gen_s = time.perf_counter() - t0
    data_mb = (ct.stat().st_size + seg.stat().st_size) / 1e6
    py = sys.executable
    png = folder / "bench_render.png"
    zarr_out = folder / f"{ct.name[:-4]}.ome.zarr"
    tc = [py, "-m", "tagcast.cli.main"]
    rows = {
        "plain full read (np.fromfile, CT + labels)": [py, "-c", _PLAIN_READ, str(ct), str(seg)],
        "tagcast info CT": tc + ["info", str(ct), "--json"],
        "tagcast render CT + labels": tc + ["render", str(ct), "--labels", str(seg), "-o", str(png),
                                            "--force", "--size", render_size] + extra,
    }
    # a budget the full resolution does not fit: the pyramid level is built (cold cache), then
    # mapped from the pyramid cache (warm) — a private cache folder, emptied first
    coarse = tc + ["render", str(ct), "--labels", str(seg), "-o", str(png), "--force", "--size",
                   render_size, "--gpu-budget", f"{coarse_budget:g}"] + extra
    rows[f"render, --gpu-budget {coarse_budget:g} (pyramid cache cold)"] = coarse
    rows[f"render, --gpu-budget {coarse_budget:g} (pyramid cache warm)"] = coarse
    cache_dir = folder / "pyramid_cache"
    shutil.rmtree(cache_dir, ignore_errors=True)
    env = dict(os.environ, TAGCAST_PYRAMID_CACHE=str(cache_dir))
    if with_view and shutil.which("xvfb-run"):
        rows["tagcast view --frames 1 (Xvfb) CT + labels"] = [
            "xvfb-run", "-a", "-s", "-screen 0 1280x800x24", *tc, "view", str(ct), "--labels",
            str(seg), "--frames", "1", "--size", "1280x800"]
    if with_zarr:
        if not zarr_out.exists():
            rows["tagcast convert → OME-Zarr (once)"] = tc + [
                "convert", str(ct), "--labels", str(seg), "-o", str(zarr_out)]
        rows["tagcast render OME-Zarr (+ its labels)"] = tc + [
            "render", str(zarr_out), "-o", str(png), "--force", "--size", render_size] + extra
        if with_view:
            stats = folder / "bench_view_stats.json"
            rows["tagcast view OME-Zarr --frames 1 (headless EGL): first coarse frame"] = (
                tc + ["view", str(zarr_out), "--frames", "1", "--size", "1280x800", "--stats", str(stats)],
                stats)
            rows["viewer on the OME-Zarr, frames until refined (headless EGL)"] = (
                [py, "-c", _REFINE, str(zarr_out), "-"], None)
    if only:   # the reference row always runs: every figure is read beside it
        ref_name = next(iter(rows))
        rows = {k: v for k, v in rows.items() if k == ref_name or any(o in k for o in only)}
    results = {}
    out.write(f"\n{ct.name} + labels: {data_mb:.0f} MB on disk (generated/reused in {gen_s:.1f} s)\n")
    out.write("| command | wall s | CPU s | peak RSS MB | × plain read (wall) | rc |\n|---|---:|---:|---:|---:|---:|\n")
    ref = None
    for name, cmd in rows.items():
        stats = None
        if isinstance(cmd, tuple):   # a viewer row: headless, and what its stats/stdout say
            cmd, stats = cmd
            if stats is not None:
                Path(stats).unlink(missing_ok=True)   # view refuses to overwrite its --stats file
            r = measure(cmd, env=_headless_env())
            r.update(_viewer_figures(r, stats))
        else:
            r = measure(cmd, env=env)
        results[name] = r
        if ref is None:
            ref = r["wall_s"]
        out.write(f"| {name} | {r['wall_s']:.2f} | {r['cpu_s']:.2f} | {r['peak_rss_mb']:.0f} | "
                  f"{r['wall_s'] / max(ref, 1e-3):.1f} | {r['rc']} |\n")
        if r["rc"] != 0:
            out.write(f"    stderr: {r['stderr'].strip()[-400:]}\n")
        if r.get("viewer"):
            out.write(f"    {r['viewer']}\n")
        out.flush()
    zr = results.get("tagcast render OME-Zarr (+ its labels)")
    if zr is not None:
        out.write(f"target: OME-Zarr render peak RSS {zr['peak_rss_mb']:.0f} MB vs ≤ 2000 MB "
                  f"({'met' if zr['peak_rss_mb'] <= 2000 else 'NOT met'})\n")
    first = [r["first_frame_s"] for r in results.values() if r.get("first_frame_s") is not None]
    if first:
        out.write(f"target: viewer's first (coarse) frame {first[0]:.1f} s after launch vs ≤ 5 s "
                  f"({'met' if first[0] <= 5 else 'NOT met'})\n")
    render = results.get("tagcast render CT + labels")
    if render is None:
        return {"size_gb": size_gb, "shape": shape_for(size_gb), "data_mb": round(data_mb, 1),
                "results": {k: {kk: vv for kk, vv in v.items() if kk != "stdout"}
                            for k, v in results.items()}}
    target_s = 3 * ref + 5
    target_mb = 1.2 * data_mb + 500
    out.write(f"targets: render wall {render['wall_s']:.1f} s vs ≤ {target_s:.1f} s "
              f"({'met' if render['wall_s'] <= target_s else 'NOT met'}); peak RSS "
              f"{render['peak_rss_mb']:.0f} MB vs ≤ {target_mb:.0f} MB "
              f"({'met' if render['peak_rss_mb'] <= target_mb else 'NOT met'})\n")
    return {"size_gb": size_gb, "shape": shape_for(size_gb), "data_mb": round(data_mb, 1),
            "results": {k: {kk: vv for kk, vv in v.items() if kk not in ("stdout",)}
                        for k, v in results.items()}}


# ---- stored orientations, axis orders, label counts and formats, from a real CT (issue 19) ----
#: every case of the matrix: orientation as stored, disk axis order, labels, format
ORIENTATIONS, ORDERS, LABEL_COUNTS, FORMATS = ("LPS", "LAS", "RASobl"), ("F", "C"), (4, 300), ("nifti", "nrrd")
#: the issue's render: membership, unshaded, 512²
MATRIX_RENDER = ["--mode", "membership", "--shading", "off", "--size", "512x512"]


def matrix_cases(spec: str = "all") -> list[tuple[str, str, int, str]]:
    """Cases named ``ORIENT-ORDER-LABELS-FORMAT`` (e.g. ``LPS-F-4-nifti``, ``LAS-C-300-nrrd``,
    ``LPS-F-4-zarr``: the OME-Zarr that ``tagcast convert`` makes of that NIfTI), comma
    separated; ``all``: every NIfTI and NRRD case and the OME-Zarr of each orientation."""
    if spec == "all":
        out = [(o, r, n, f) for f in FORMATS for o in ORIENTATIONS for r in ORDERS for n in LABEL_COUNTS]
        return out + [(o, "F", n, "zarr") for o in ORIENTATIONS for n in LABEL_COUNTS]
    cases = []
    for name in spec.split(","):
        o, r, n, f = name.strip().split("-")
        cases.append((o, r, int(n), f))
    return cases


def _generate_case(folder: Path, shape, case) -> tuple[Path, Path]:
    """The case's files, generated in a child process (the bench stays small)."""
    o, r, n, f = case
    code = ("import sys; from pathlib import Path; from benchmarks._bigvol_real import write_case; "
            "c, l = write_case(Path(sys.argv[1]), tuple(map(int, sys.argv[2].split('x'))), sys.argv[3], "
            "sys.argv[4], int(sys.argv[5]), sys.argv[6]); print(c); print(l)")
    done = subprocess.run([sys.executable, "-c", code, str(folder), "x".join(map(str, shape)), o, r,
                           str(n), "nifti" if f == "zarr" else f], check=True, capture_output=True, text=True)
    ct, lab = done.stdout.split()[-2:]
    return Path(ct), Path(lab)


def run_matrix(folder: Path, size_gb: float, cases, *, budget: str | None = None, with_view: bool = False,
               before: str | None = None, out=sys.stdout) -> list[dict]:
    """One row per case: a plain read of its two files and ``tagcast render`` (membership,
    unshaded, 512²) measured one after the other, with the targets of issue 19 item 4."""
    from benchmarks._bigvol_real import PROVENANCE

    shape = shape_for(size_gb)
    py = sys.executable
    tc = [py, "-m", "tagcast.cli.main"]
    png = folder / "bench_matrix.png"
    out.write(f"\nreal-CT cases at {'×'.join(map(str, shape))} (int16 CT; {PROVENANCE})\n")
    out.write(f"load average at start {_load()}\n")   # CPU time is fair on a loaded machine, wall is not
    out.write("| case | data MB | plain read wall s / CPU s | render wall s / CPU s | peak RSS MB | "
              "first-picture target (2 × plain + 3) wall s / CPU s | met wall / CPU | RSS target MB | met | "
              "render ÷ plain read wall / CPU |\n"
              "|---|---:|---:|---:|---:|---:|---|---:|---|---:|\n")
    rows = []
    for case in cases:
        name = "-".join(map(str, case))
        try:
            ct, lab = _generate_case(folder, shape, case)
        except subprocess.CalledProcessError as err:
            out.write(f"| {name} | – | – | – | – | – | not run: {err.stderr.strip()[-200:]} | – | – | – |\n")
            continue
        files = [ct, lab]
        render_in = [str(ct), "--labels", str(lab)]
        extra = []
        if case[3] == "zarr":
            zarr = ct.with_name(f"{ct.stem}_labels{case[2]}.ome.zarr")
            if not zarr.exists():
                conv = measure(tc + ["convert", str(ct), "--labels", str(lab), "-o", str(zarr)])
                out.write(f"    (convert → {zarr.name}: {conv['wall_s']:.1f} s, {conv['peak_rss_mb']:.0f} MB"
                          f", rc {conv['rc']})\n")
            files, render_in = [zarr], [str(zarr)]
        data_mb = sum(_size(p) for p in files) / 1e6
        plain = measure([py, "-c", _PLAIN_ANY, *map(str, files)])
        if budget:
            extra = ["--gpu-budget", budget]
        r = measure(tc + ["render", *render_in, "-o", str(png), "--force", *MATRIX_RENDER, *extra])
        t_s, t_mb = 2 * plain["wall_s"] + 3, 1.2 * data_mb + 500
        t_cpu = 2 * plain["cpu_s"] + 3     # the same target on CPU time: fair on a loaded machine
        if case[3] == "zarr":
            t_mb = 1500.0     # item 4: the OME-Zarr render within 1.5 GB at the default budget
        row = {"case": name, "data_mb": round(data_mb), "plain": plain, "render": r,
               "target_s": round(t_s, 1), "target_cpu_s": round(t_cpu, 1), "target_mb": round(t_mb)}
        rows.append(row)
        ok_s = "yes" if r["wall_s"] <= t_s and r["rc"] == 0 else "NO"
        ok_cpu = "yes" if r["cpu_s"] <= t_cpu and r["rc"] == 0 else "NO"
        ok_mb = "yes" if r["peak_rss_mb"] <= t_mb and r["rc"] == 0 else "NO"
        out.write(f"| {name} | {data_mb:.0f} | {plain['wall_s']:.2f} / {plain['cpu_s']:.2f} | "
                  f"{r['wall_s']:.2f} / {r['cpu_s']:.2f} | {r['peak_rss_mb']:.0f} | {t_s:.1f} / {t_cpu:.1f} | "
                  f"{ok_s} / {ok_cpu} | {t_mb:.0f} | {ok_mb} | "
                  f"{r['wall_s'] / max(plain['wall_s'], 1e-3):.1f} / {r['cpu_s'] / max(plain['cpu_s'], 1e-3):.1f} |\n")
        if r["rc"] != 0:
            out.write(f"    stderr: {r['stderr'].strip()[-300:]}\n")
        if before:   # the same render by another tagcast (an older commit's package folder)
            b = measure(tc + ["render", *render_in, "-o", str(png), "--force", *MATRIX_RENDER, *extra],
                        env=dict(os.environ, PYTHONPATH=before))
            out.write(f"    before ({before}): render {b['wall_s']:.2f} s wall / {b['cpu_s']:.2f} CPU s, "
                      f"peak RSS {b['peak_rss_mb']:.0f} MB, rc {b['rc']}\n")
            row["before"] = b
        if with_view and case[3] == "zarr":
            stats = folder / "bench_matrix_view.json"
            stats.unlink(missing_ok=True)     # view refuses to overwrite its --stats file
            v = measure(tc + ["view", render_in[0], "--frames", "1", "--size", "1280x800", "--stats",
                              str(stats)], env=_headless_env())
            fig = _viewer_figures(v, stats)
            out.write(f"    view --frames 1 (headless EGL): {v['wall_s']:.2f} s wall, {v['cpu_s']:.2f} CPU s, "
                      f"peak RSS {v['peak_rss_mb']:.0f} MB (target ≤ 1500: "
                      f"{'met' if v['peak_rss_mb'] <= 1500 and v['rc'] == 0 else 'NOT met'}), rc {v['rc']}; "
                      f"{fig.get('viewer', '')}\n")
            row["view"] = v
        out.flush()
    out.write(f"load average at end {_load()}\n")
    return rows


def _load() -> str:
    """The 1, 5 and 15 minute load averages, as ``uptime`` prints them."""
    try:
        return ", ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "unknown"


def _size(path: Path) -> int:
    if path.is_dir():
        return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())
    return path.stat().st_size


#: the plain read of any files or folders (an OME-Zarr: every chunk file), held like a viewer would
_PLAIN_ANY = """
import sys, numpy as np
from pathlib import Path
keep, total = [], 0
for p in map(Path, sys.argv[1:]):
    for f in ([p] if p.is_file() else sorted(q for q in p.rglob("*") if q.is_file())):
        a = np.fromfile(f, dtype=np.uint8)
        total += int(a[::4096].sum())
        keep.append(a)
print(total)
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="0.25,1", help="GB of CT per run, comma list (default 0.25,1)")
    ap.add_argument("--folder", default="/tmp/tagcast_bigvol", help="where the generated files live")
    ap.add_argument("--render-size", default="512x512")
    ap.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    ap.add_argument("--no-zarr", action="store_true", help="skip the OME-Zarr rows")
    ap.add_argument("--no-view", action="store_true", help="skip the viewer rows")
    ap.add_argument("--only", default="", metavar="WORDS",
                    help="comma list: run only the rows whose name holds one of these (and the "
                    "plain-read reference), e.g. --only OME-Zarr")
    ap.add_argument("--coarse-budget", type=float, default=300.0,
                    help="--gpu-budget MB of the pyramid-cache rows (default 300)")
    ap.add_argument("--matrix", default="", metavar="CASES",
                    help="issue 19's real-CT cases instead of the phantom: 'all' or a comma list "
                    "like LPS-F-4-nifti,LAS-C-300-nrrd,LPS-F-4-zarr (see matrix_cases)")
    ap.add_argument("--before", default=None, metavar="DIR",
                    help="also time each matrix render with the tagcast package in DIR (PYTHONPATH)")
    ap.add_argument("--budget", default=None, help="--gpu-budget MB of the matrix renders (default: tagcast's)")
    ap.add_argument("render_args", nargs="*", help="extra arguments for tagcast render (after --)")
    args = ap.parse_args(argv)
    folder = Path(args.folder)
    if args.matrix:
        runs = [run_matrix(folder, float(s), matrix_cases(args.matrix), budget=args.budget,
                           with_view=not args.no_view, before=args.before) for s in args.sizes.split(",")]
        if args.json:
            Path(args.json).write_text(json.dumps(runs, indent=2))
        return 0
    runs = [run_size(folder, float(s), render_size=args.render_size, extra=args.render_args,
                     with_zarr=not args.no_zarr, with_view=not args.no_view,
                     only=tuple(w for w in args.only.split(",") if w), coarse_budget=args.coarse_budget)
            for s in args.sizes.split(",")]
    if args.json:
        Path(args.json).write_text(json.dumps(runs, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
