"""Empty-space skipping: the old 16³ brick codes against the fine skip cells, side by side.

Samples per frame (counted by the shader), samples inside visible objects (the floor), their
ratio and CPU ms per frame, for every object visible and for bone only, on the shared chest CT
(``example_ct_sm`` + ``example_seg``; skipped with a note when ``../shared/data/totalseg`` is
absent) and on the demo torso at 256³; then the time a focus change takes to update the skipping
structure (codes, distance transform, upload — no occupancy rebuild), the one-off build of each
structure, and peak RSS.  Membership sampling, unshaded, step 1 voxel, the camera turning 360°
over the views; CPU ms is the median over the views (llvmpipe renders on CPU threads, so process
CPU time is the steady figure on a shared machine).  All rows come from one run.

    python3 -m benchmarks.skip_bench            # 256² px, 4 views, demo 256³
    python3 -m benchmarks.skip_bench --quick    # 128² px, 2 views, demo 64³

"old 16³ bricks" reproduces the skipping before the skip cells: per-brick codes from
:class:`tagcast.renderer.bricks.BrickOccupancy` (footprint dilated by one voxel on both sides),
distance-coded jumps over empty bricks, every sample inside a visible brick taken.  "cells" is
today's renderer (:mod:`tagcast.renderer.skip_cells`).  Targets (issue 12, item 3): ratio ≤ 4×
with every object visible, ≤ 8× with a sparse focus, on the chest CT.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

TOTALSEG = Path(__file__).resolve().parents[2] / "shared" / "data" / "totalseg"
TARGETS = {"every object": 4.0, "bone only": 8.0}


def legacy_renderer(ctx):
    """A VolumeRenderer that skips like the code before the skip cells (16³ brick codes)."""
    from tagcast.renderer.renderer import VolumeRenderer
    from tagcast.renderer.skip_cells import visible_codes

    class LegacyBrickSkip(VolumeRenderer):
        def _skip_codes(self, tagged, focus, tf_vis):
            if not tagged:
                return visible_codes(tf_vis)
            codes = self._occupancy.codes(focus, tf_vis)
            # the shader reads sub-cell bits now: mark every sub-cell of a visible brick
            return np.where((codes & 1) != 0, codes | np.uint32(0xFF << 24), 0).astype(np.uint32)

    return LegacyBrickSkip(ctx, brick_size=16, skip_cell=16)


STRUCTURES = (("old 16³ bricks", legacy_renderer), ("cells", None))


def _renderer(ctx, which):
    from tagcast.renderer.renderer import VolumeRenderer

    return which(ctx) if which is not None else VolumeRenderer(ctx)


def chest_ct():
    """(name, volume, labels, {focus name: LUT}) of the shared CT, or None when absent."""
    if not (TOTALSEG / "example_seg.nii.gz").exists():
        return None
    from tagcast.io import load_labels, load_volume
    from tagcast.model.lut import LookupTable

    vol = load_volume(str(TOTALSEG / "example_ct_sm.nii.gz"))
    labels = load_labels(str(TOTALSEG / "example_seg.nii.gz"), like=vol)
    every = LookupTable.for_values(labels.values)
    bone = every.copy()
    bone.set_focus([int(v) for v in labels.values[1:] if 25 <= v <= 50 or 69 <= v <= 116])
    return "chest CT 122×101×30", vol, labels, {"every object": every, "bone only": bone}


def demo(size):
    from tagcast.assets.demo import load_demo

    vol, labels, every = load_demo(size)
    bone = every.copy()
    bone.set_focus([4, 5, 6])  # ribs, sternum, spine
    return f"demo {size}³", vol, labels, {"every object": every, "bone only": bone}


def frame_rows(ctx, scene, px, views, out):
    """One row per (focus, structure): samples, in objects, ratio, CPU and wall ms per frame."""
    from tagcast.model.camera import OrbitCamera
    from tagcast.model.render_settings import RenderSettings
    from tagcast.renderer.turntable import measure_turntable

    name, vol, labels, luts = scene
    fbo = ctx.simple_framebuffer((px, px))
    rows = []
    try:
        for label, which in STRUCTURES:
            r = _renderer(ctx, which)
            r.set_volume(vol, labels)
            try:
                for focus, lut in luts.items():
                    cam = OrbitCamera.framing(vol.affine, vol.data.shape)
                    s = RenderSettings(mode="membership", shading=False, step=1.0)
                    m = measure_turntable(r, fbo, (px, px), cam, lut, s, views)
                    row = {"scene": name, "focus": focus, "structure": label, "cell": r.skip_cell,
                           "samples": m["samples"], "in_objects": m["in_objects"],
                           "ratio": m["samples"] / max(m["in_objects"], 1.0),
                           "cpu_ms": m["cpu_ms"], "wall_ms": m["wall_ms"]}
                    rows.append(row)
                    out.write(f"  {name:<22} {focus:<13} {label:<15} ratio {row['ratio']:6.1f}  "
                              f"cpu {row['cpu_ms']:7.1f} ms\n")
                    out.flush()
            finally:
                r.release()
    finally:
        fbo.release()
    return rows


def update_rows(ctx, scene, toggles, out):
    """Focus-change cost per structure: the renderer's per-frame table sync right after hiding
    (or showing again) one object — codes, distance transform, upload; no occupancy rebuild —
    median CPU and wall ms over ``toggles`` changes, plus the one-off build at set_labels."""
    from tagcast.model.render_settings import RenderSettings

    name, vol, labels, luts = scene
    lut = luts["every object"].copy()
    hide = int(labels.values[-1])
    rows = []
    for label, which in STRUCTURES:
        r = _renderer(ctx, which)
        try:
            t0, c0 = time.perf_counter(), time.process_time()
            r.set_volume(vol, labels)
            build_wall, build_cpu = time.perf_counter() - t0, time.process_time() - c0
            s = RenderSettings(mode="membership", shading=False)
            r._sync_tables(lut, s, True)  # the first codes (numba warm-up)
            cpu, wall = [], []
            for i in range(toggles):
                lut.update(hide, visible=(i % 2 == 1))
                t0, c0 = time.perf_counter(), time.process_time()
                r._sync_tables(lut, s, True)
                wall.append(1e3 * (time.perf_counter() - t0))
                cpu.append(1e3 * (time.process_time() - c0))
            lut.update(hide, visible=True)
            row = {"scene": name, "structure": label, "cell": r.skip_cell,
                   "grid": list(r.textures._last["bricks"].shape),
                   "update_cpu_ms": float(np.median(cpu)), "update_wall_ms": float(np.median(wall)),
                   "build_s_wall": build_wall, "build_s_cpu": build_cpu}
            rows.append(row)
            out.write(f"  update {name:<15} {label:<15} {row['update_cpu_ms']:7.1f} ms CPU\n")
            out.flush()
        finally:
            r.release()
    return rows


def format_tables(frames, updates, meta) -> str:
    lines = [f"{meta['px']}×{meta['px']} px, {meta['views']} views turning, membership, unshaded, step 1 voxel, "
             f"{meta['gl_renderer']}", "",
             "| scene | focus | skipping | cell | samples/frame | in visible objects | ratio | CPU ms/frame | wall ms |",
             "|---|---|---|---:|---:|---:|---:|---:|---:|"]
    for r in frames:
        lines.append(f"| {r['scene']} | {r['focus']} | {r['structure']} | {r['cell']} | {r['samples']:,.0f} | "
                     f"{r['in_objects']:,.0f} | {r['ratio']:.1f}× | {r['cpu_ms']:.1f} | {r['wall_ms']:.1f} |")
    lines += ["", "| scene | skipping | code grid | focus change: update CPU ms | wall ms | "
              "one-off set_volume + set_labels s CPU (wall) |", "|---|---|---|---:|---:|---:|"]
    for u in updates:
        grid = "×".join(str(v) for v in u["grid"])
        lines.append(f"| {u['scene']} | {u['structure']} | {grid} | {u['update_cpu_ms']:.1f} | "
                     f"{u['update_wall_ms']:.1f} | {u['build_s_cpu']:.2f} ({u['build_s_wall']:.2f}) |")
    ct = [r for r in frames if r["scene"].startswith("chest CT") and r["structure"] == "cells"]
    if ct:
        lines += ["", "| target (chest CT, cells) | measured | limit | met |", "|---|---:|---:|:---:|"]
        for r in ct:
            limit = TARGETS[r["focus"]]
            lines.append(f"| ratio, {r['focus']} | {r['ratio']:.1f}× | ≤ {limit:.0f}× | "
                         f"{'yes' if r['ratio'] <= limit else 'NO'} |")
    lines += ["", f"peak RSS {meta['peak_rss_mb']:.0f} MB, {meta['seconds']:.0f} s"]
    return "\n".join(lines) + "\n"


def run_bench(*, px, views, demo_size, toggles, out=sys.stdout):
    from benchmarks._metrics import peak_rss
    from tagcast.renderer.context import headless_context

    t0 = time.perf_counter()
    ctx = headless_context()
    scenes = []
    ct = chest_ct()
    if ct is None:
        out.write(f"  chest CT skipped: {TOTALSEG} is absent (the shared TotalSegmentator examples)\n")
    else:
        scenes.append(ct)
    big = demo(demo_size)
    scenes.append(big)
    frames = [row for scene in scenes for row in frame_rows(ctx, scene, px, views, out)]
    updates = update_rows(ctx, big, toggles, out)
    meta = {"px": px, "views": views, "demo_size": demo_size, "gl_renderer": ctx.info.get("GL_RENDERER", ""),
            "peak_rss_mb": peak_rss() / 2**20, "seconds": time.perf_counter() - t0}
    ctx.release()
    return frames, updates, meta


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python3 -m benchmarks.skip_bench", description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="smoke run: 128² px, 2 views, demo 64³")
    ap.add_argument("--pixels", type=int, default=None, help="image side (default 256; quick 128)")
    ap.add_argument("--views", type=int, default=None, help="views per row (default 4; quick 2)")
    ap.add_argument("--demo-size", type=int, default=None, help="demo grid size (default 256; quick 64)")
    ap.add_argument("--toggles", type=int, default=None, help="focus changes timed (default 8; quick 2)")
    ap.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    args = ap.parse_args(argv)
    px = args.pixels or (128 if args.quick else 256)
    views = args.views or (2 if args.quick else 4)
    size = args.demo_size or (64 if args.quick else 256)
    toggles = args.toggles or (2 if args.quick else 8)
    print(f"skip_bench: {px}×{px} px, {views} views, demo {size}³")
    frames, updates, meta = run_bench(px=px, views=views, demo_size=size, toggles=toggles)
    print()
    print(format_tables(frames, updates, meta))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"meta": meta, "frames": frames, "updates": updates}, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
