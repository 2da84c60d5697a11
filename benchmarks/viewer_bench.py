"""Viewer responsiveness: CPU and wall milliseconds per frame while the user drags, and when idle.

Drives the real viewer frame (panel + slices + 3D view) at 960×640 on the demo volume, either
headless (EGL framebuffer, the same code as the window) or in the real glfw window under Xvfb,
and prints a JSON summary.  A "drag" frame orbits the camera by 6 px as a mouse drag does, so the
3D view re-renders at the reduced drag quality (``ViewerState.drag_scale`` / ``drag_step`` /
``drag_shading``); "idle" frames change nothing (no raymarch); "refine" is the one full-quality
frame after the drag ends.

CPU time is ``time.process_time`` of the whole process — llvmpipe renders on CPU threads, so this
is the stable cost figure on a software-GL machine (wall time varies with other load).

    python3 benchmarks/viewer_bench.py                       # headless, demo 192³, 40 drag frames
    python3 benchmarks/viewer_bench.py --window              # the glfw window (needs DISPLAY/Xvfb)
    python3 benchmarks/viewer_bench.py --size 96 --frames 20 --json out.json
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

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def headless(demo_size: int, frames: int, screen=(960, 640), drag=None) -> dict:
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    import numpy as np
    from tagcast.assets.demo import load_demo
    from tagcast.model.state import ViewerState
    from tagcast.viewer.actions import camera as camera_actions
    from tagcast.viewer.actions import scene
    from tagcast.viewer.headless_ui import HeadlessUI

    state = ViewerState()
    vol, labels, lut = load_demo(demo_size)
    scene.load_scene(state, vol, labels, lut)
    for name, value in (drag or {}).items():
        if value is not None:
            setattr(state, name, value)
    with HeadlessUI(state, screen) as ui:
        for _ in range(3):           # warm-up: shader compile, font atlas, first full frame
            ui.frame()
        ui.clock.__init__()
        for _ in range(5):
            ui.frame()               # idle
        camera_actions.begin_drag(state)
        for _ in range(frames):
            camera_actions.orbit(state, 6.0, 0.0)
            ui.frame()
        camera_actions.end_drag(state)
        ui.frame()                   # refine
        c = ui.clock
        drag = [x for x, d in zip(c.cpu_ms, c.dragging) if d]
        drag_wall = [x for x, d in zip(c.wall_ms, c.dragging) if d]
        idle = c.cpu_ms[:5]
        stats = ui.frame_ui.last_render_stats
        return {
            "mode": "headless", "screen": list(screen), "demo_size": demo_size,
            "view3d_px": [round(ui.frame_ui.view3d_rect.w), round(ui.frame_ui.view3d_rect.h)],
            "drag_settings": {"resolution_scale": state.drag_scale, "min_step": state.drag_step,
                              "shading": state.drag_shading},
            "drag_frames": len(drag),
            "drag_cpu_ms_median": round(float(np.median(drag)), 1),
            "drag_cpu_ms_p90": round(float(np.percentile(drag, 90)), 1),
            "drag_wall_ms_median": round(float(np.median(drag_wall)), 1),
            "idle_cpu_ms_median": round(float(np.median(idle)), 1),
            "refine_cpu_ms": round(c.cpu_ms[-1], 1), "refine_wall_ms": round(c.wall_ms[-1], 1),
            "refine_size": list(stats.size) if stats else None,
            "renderer": ui.ctx.info.get("GL_RENDERER", ""),
        }


def window(demo_size: int, frames: int) -> dict:
    import numpy as np

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "stats.json"
        # frame 0: full quality (shader compile), frames 1..N: drag, the last frame: refine
        cmd = [sys.executable, "-m", "tagcast", "view", "--demo", "--demo-size", str(demo_size),
               "--size", "960x640", "--frames", str(frames + 2), "--simulate-drag", "--stats", str(out)]
        res = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
        if res.returncode != 0:
            raise SystemExit(res.stderr.strip())
        s = json.loads(out.read_text())
    drag = [x for x, d in zip(s["cpu_ms"][1:], s["dragging"][1:]) if d]
    drag_wall = [x for x, d in zip(s["wall_ms"][1:], s["dragging"][1:]) if d]
    return {"mode": "window", "screen": s["window_size"], "framebuffer": s["framebuffer_size"],
            "demo_size": demo_size, "drag_frames": len(drag),
            "drag_cpu_ms_median": round(float(np.median(drag)), 1),
            "drag_cpu_ms_p90": round(float(np.percentile(drag, 90)), 1),
            "drag_wall_ms_median": round(float(np.median(drag_wall)), 1),
            "refine_cpu_ms": round(s["cpu_ms"][-1], 1), "renderer": s["renderer"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=192, help="demo voxels per axis (default 192)")
    ap.add_argument("--frames", type=int, default=40, help="drag frames (default 40)")
    ap.add_argument("--window", action="store_true", help="the real glfw window (needs a display)")
    ap.add_argument("--json", help="also write the summary here")
    ap.add_argument("--drag-scale", type=float, help="headless: override ViewerState.drag_scale")
    ap.add_argument("--drag-step", type=float, help="headless: override ViewerState.drag_step")
    ap.add_argument("--drag-shading", type=int, choices=(0, 1), help="headless: drag_shading")
    args = ap.parse_args()
    t0 = time.perf_counter()
    drag = {"drag_scale": args.drag_scale, "drag_step": args.drag_step,
            "drag_shading": None if args.drag_shading is None else bool(args.drag_shading)}
    summary = (window(args.size, args.frames) if args.window
               else headless(args.size, args.frames, drag=drag))
    summary["bench_seconds"] = round(time.perf_counter() - t0, 1)
    text = json.dumps(summary, indent=1)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")


if __name__ == "__main__":
    main()
