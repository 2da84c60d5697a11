"""Renderer speed: every sampling mode, with and without ID-based skipping, beside vispy's Volume.

Headless (EGL), the demo phantom at 256³ (``load_demo(256)``), 512×512, step 1 voxel, the camera
turning 360° over the frames, median CPU ms per frame (process CPU time from the start of the
draw to the end of glFinish — llvmpipe's threads included; stable under contention, unlike wall
time, which is also printed).  All rows come from one run on one machine.

    python3 -m benchmarks.render_bench             # the full table (slow on 2 shared cores)
    python3 -m benchmarks.render_bench --quick     # a smoke run (64³, 128×128, 2 frames)

Rows: ``baseline`` is standard ray casting (trilinear intensity + the global transfer function,
early termination, no ID skipping) — the comparator, with the CT preset transfer function (air
and lung clear, soft tissue faint, bone opaque: it shows the anatomy the tagged pictures show);
``baseline, grey-ramp TF`` is the same with the generic ramp over the value range, which turns
the body opaque near the skin so early termination stops rays sooner (given for honesty: ratios
depend on the comparator's transfer function); ``baseline+skip`` adds classic empty-space
skipping (bricks where the transfer function is transparent over the brick's intensity range) —
not part of the comparator, shown for completeness; tagged modes use the demo LUT; vispy runs
``scene.visuals.Volume`` (method "translucent", relative_step_size 1) with the same transfer
function, volume, camera and size, in a child process (benchmarks/vispy_reference.py).  Samples
per frame are counted by the shader; "in objects" is the floor skipping could reach (samples that
land in a visible object).  Shading is off in the main rows (vispy's translucent mode is
unshaded); shaded rows follow.  Targets (issue 4): nearest+skip ≤ 0.5× baseline; snap+skip and
membership+skip ≤ 1.0× baseline; baseline ≤ 0.8× vispy.
"""

from __future__ import annotations

import argparse
import json
import sys
import time


TARGETS = [("nearest+skip", "baseline", 0.5), ("snap+skip", "baseline", 1.0),
           ("membership+skip", "baseline", 1.0), ("baseline", "vispy", 0.8)]


def _rows(shaded: bool):
    rows = [("baseline", "baseline", False, False), ("baseline, grey-ramp TF", "baseline", False, False),
            ("baseline+skip (TF-empty bricks)", "baseline", True, False),
            ("rgba", "rgba", False, False),
            ("nearest", "nearest", False, False), ("nearest+skip", "nearest", True, False),
            ("snap", "snap", False, False), ("snap+skip", "snap", True, False),
            ("membership", "membership", False, False), ("membership+skip", "membership", True, False)]
    if shaded:
        rows += [("baseline shaded", "baseline", False, True), ("nearest+skip shaded", "nearest", True, True),
                 ("snap+skip shaded", "snap", True, True), ("membership+skip shaded", "membership", True, True)]
    return rows


def run_bench(size_vox: int, size_px: int, frames: int, *, vispy: bool, shaded: bool, out=sys.stdout):
    from tagcast.model.camera import OrbitCamera
    from tagcast.renderer.renderer import OffscreenRenderer
    from tagcast.renderer.turntable import measure_turntable
    from tagcast.model.render_settings import RenderSettings, ct_transfer_function, transfer_function_for_range
    from tagcast.assets.demo import load_demo

    t0 = time.perf_counter()
    vol, labels, lut = load_demo(size_vox)
    off = OffscreenRenderer(vol, labels, (size_px, size_px))
    ctx = off.ctx
    off.fbo.use()
    cam = OrbitCamera.framing(vol.affine, vol.data.shape)
    tf = ct_transfer_function()  # the demo is CT in HU
    results = {}
    with off:
        for name, mode, skip, shading in _rows(shaded):
            row_tf = transfer_function_for_range(*vol.value_range()) if "grey-ramp" in name else tf
            s = RenderSettings(mode=mode, skip=skip, shading=shading, step=1.0, transfer_function=row_tf)
            results[name] = measure_turntable(off.renderer, off.fbo, off.size, cam, lut, s, frames)
            r = results[name]
            out.write(f"  {name:<24} cpu {r['cpu_ms']:8.1f} ms   wall {r['wall_ms']:8.1f} ms\n")
            out.flush()
    if vispy:
        from benchmarks.vispy_reference import transfer_function_table, vispy_available, vispy_frame_times

        ok, why = vispy_available()
        if ok:
            clim = vol.value_range()
            res = vispy_frame_times(vol.data, size=(size_px, size_px), frames=frames,
                                    azimuths=[360.0 * i / frames for i in range(frames)],
                                    clim=clim, cmap=transfer_function_table(tf, clim), relative_step_size=1.0,
                                    affine=vol.affine, fov=cam.fov, zoom=cam.zoom)
            results["vispy"] = {"cpu_ms": res["cpu_ms_median"], "wall_ms": res["wall_ms_median"],
                                "samples": None, "in_objects": None, "skipped": None}
        else:
            out.write(f"  vispy skipped: {why}\n")
    meta = {"volume": list(vol.data.shape), "size": [size_px, size_px], "frames": frames, "step_voxels": 1.0,
            "seconds": round(time.perf_counter() - t0, 1), "gl_renderer": ctx.info.get("GL_RENDERER", "")}
    return results, meta


def format_table(results: dict, meta: dict) -> str:
    lines = [f"volume {meta['volume'][0]}³ demo, {meta['size'][0]}×{meta['size'][1]} px, step 1 voxel, "
             f"{meta['frames']} frames turning, {meta['gl_renderer']}", "",
             "| row | CPU ms/frame (median) | wall ms | × baseline | samples/frame | in visible objects | skipped |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    base = results.get("baseline", {}).get("cpu_ms")
    for name, r in results.items():
        ratio = f"{r['cpu_ms'] / base:.2f}" if base else "–"
        smp = f"{r['samples'] / 1e6:.2f} M" if r["samples"] is not None else "–"
        ins = f"{r['in_objects'] / 1e6:.2f} M" if r["in_objects"] is not None else "–"
        skp = f"{100 * r['skipped']:.0f} %" if r["skipped"] is not None else "–"
        lines.append(f"| {name} | {r['cpu_ms']:.1f} | {r['wall_ms']:.1f} | {ratio} | {smp} | {ins} | {skp} |")
    lines += ["", "| target | measured | limit | met |", "|---|---:|---:|:---:|"]
    for a, b, limit in TARGETS:
        if a in results and b in results:
            q = results[a]["cpu_ms"] / results[b]["cpu_ms"]
            lines.append(f"| {a} / {b} | {q:.2f} | ≤ {limit} | {'yes' if q <= limit else 'NO'} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python3 -m benchmarks.render_bench", description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="smoke run: 64³, 128×128, 2 frames")
    ap.add_argument("--size", type=int, default=None, help="demo grid size (default 256; quick 64)")
    ap.add_argument("--pixels", type=int, default=None, help="image side (default 512; quick 128)")
    ap.add_argument("--frames", type=int, default=None, help="frames per row (default 6; quick 2)")
    ap.add_argument("--no-vispy", action="store_true", help="leave out the vispy row")
    ap.add_argument("--shaded", action="store_true", help="add shaded rows")
    ap.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    args = ap.parse_args(argv)
    size = args.size or (64 if args.quick else 256)
    px = args.pixels or (128 if args.quick else 512)
    frames = args.frames or (2 if args.quick else 6)
    print(f"render_bench: demo {size}³, {px}×{px}, {frames} frames per row")
    results, meta = run_bench(size, px, frames, vispy=not args.no_vispy, shaded=args.shaded)
    print()
    print(format_table(results, meta))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"meta": meta, "results": results}, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
