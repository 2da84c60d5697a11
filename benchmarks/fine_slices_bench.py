"""Slice views of a big OME-Zarr at the level the screen needs (viewer.fine_slices, issue 19 item 2).

Opens the file as ``tagcast view`` does (the brick cache; the state at a coarse level), shows the
axial view maximised in a headless viewer of ``--size`` (panel hidden, so no 3D draws), and

1. frames until the level the screen needs is on show, unzoomed and at ``--zoom``×;
2. scrolls ``--planes`` planes one wheel notch at a time, each a frame then frames until its
   plane is on show — zoomed, then unzoomed (whole level-0 planes);

and reports per phase the frames, the UI thread's CPU per frame (what a frame stalls: median and
max, ``time.thread_time``), the reader thread's CPU (process less UI thread), planes and file
chunks read; the reference in the same run is a plain read of the same level-0 region through
zarr (the file's chunks decompressed, nothing kept), so the reads are a ratio to it; peak RSS.

    python3 -m benchmarks.fine_slices_bench --zarr /tmp/bv4/real_1620x1161x1063_LPS_F_labels4.ome.zarr

The machine is shared and loaded: read the CPU seconds and the ratios, not the wall times.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import numpy as np  # noqa: E402


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _frames_until_shown(ui, limit: int = 400) -> dict:
    """Frames until no plane read is pending; the UI thread's CPU per frame and the process's."""
    planes = ui.frame_ui.slice_planes
    cpu0, wall0, reads0 = time.process_time(), time.perf_counter(), planes.reads
    ui_cpu = []
    for n in range(1, limit + 1):
        t = time.thread_time()
        ui.frame()
        ui_cpu.append(time.thread_time() - t)
        if planes.pending == 0:
            break
        planes.wait()
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    return {"frames": n, "ui_cpu_s": sum(ui_cpu), "ui_frame_ms_median": 1e3 * float(np.median(ui_cpu)),
            "ui_frame_ms_max": 1e3 * max(ui_cpu), "reader_cpu_s": cpu - sum(ui_cpu),
            "cpu_s": cpu, "wall_s": wall, "planes_read": planes.reads - reads0,
            "header": ui.frame_ui.slice_headers["axial"]}


_SKIP_REFERENCE = False


def _plain_read(fine, key) -> float:
    """CPU seconds of zarr reading ``key``'s level region with nothing cached (the reference)."""
    if _SKIP_REFERENCE:
        return float("nan")
    from tagcast.io.zarr_io import LevelReader
    from tagcast.model import slices
    from tagcast.viewer.fine_slices import picture_size

    axis = slices.fixed_axis(key.view)
    a, b = slices.IN_PLANE[key.view]
    height, width = picture_size(fine, key.view, key.level)
    shape = fine.shapes[key.level]
    region = [None] * 3
    region[axis] = slice(key.index, key.index + 1)
    region[a] = slice(max(0, width - key.cols[1]), min(int(shape[a]), width - key.cols[0]))
    region[b] = slice(max(0, height - key.rows[1]), min(int(shape[b]), height - key.rows[0]))
    t = time.process_time()
    LevelReader(fine.image_path, level=key.level).read(tuple(region))
    if fine.labels_path is not None:
        LevelReader(fine.labels_path, level=key.level).read(tuple(region))
    return time.process_time() - t


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--zarr", required=True)
    p.add_argument("--budget", type=float, default=1024.0, help="--gpu-budget, MB (default 1024)")
    p.add_argument("--size", default="1280x800")
    p.add_argument("--zoom", type=float, default=4.0)
    p.add_argument("--planes", type=int, default=24)
    p.add_argument("--no-reference", action="store_true",
                   help="skip the plain reads (their zarr buffers count in the peak RSS)")
    args = p.parse_args(argv)
    global _SKIP_REFERENCE
    _SKIP_REFERENCE = args.no_reference
    from tagcast.model.state import ViewerState
    from tagcast.scene_open import open_scene
    from tagcast.viewer.actions import scene as scene_actions
    from tagcast.viewer.actions import slices as slices_actions
    from tagcast.viewer.fine_levels import fine_levels
    from tagcast.viewer.headless_ui import HeadlessUI

    w, h = (int(v) for v in args.size.split("x"))
    t = time.process_time()
    st = ViewerState()
    scene_actions.show_opened(st, open_scene(args.zarr, budget_mb=args.budget, brick_cache=True))
    fine = fine_levels(st)
    out = {"file": args.zarr, "state_level": fine.level, "level0": fine.shape0.tolist(),
           "open_cpu_s": time.process_time() - t}
    ui = HeadlessUI(st, (w, h))
    st.panel_visible = False
    views = ui.frame_ui.slice_views
    views.maximised = "axial"
    out["unzoomed"] = _frames_until_shown(ui)
    out["unzoomed"]["level"] = fine.view_level.get("axial")
    planes = ui.frame_ui.slice_planes
    key = list(planes._planes)[-1]              # the whole level-0 plane (its preview before it)
    out["unzoomed"]["region"] = {"rows": key.rows, "cols": key.cols, "level": key.level}
    out["unzoomed"]["plain_read_cpu_s"] = _plain_read(fine, key)
    views.zoom["axial"] = args.zoom
    out["zoomed"] = _frames_until_shown(ui)
    out["zoomed"]["level"] = fine.view_level.get("axial")
    key = list(planes._planes)[-1]              # the last plane read: the zoomed view's
    out["zoomed"]["region"] = {"rows": key.rows, "cols": key.cols, "level": key.level}
    out["zoomed"]["plain_read_cpu_s"] = _plain_read(fine, key)
    steps = []
    plain = 0.0
    for _ in range(args.planes):
        slices_actions.scroll_slice(st, "axial", 1)
        steps.append(_frames_until_shown(ui))
        plain += _plain_read(fine, list(planes._planes)[-1])
    out["scroll"] = {
        "planes": args.planes, "frames": sum(s["frames"] for s in steps),
        "ui_frame_ms_median": float(np.median([s["ui_frame_ms_median"] for s in steps])),
        "ui_frame_ms_max": max(s["ui_frame_ms_max"] for s in steps),
        "reader_cpu_s": sum(s["reader_cpu_s"] for s in steps),
        "plain_read_cpu_s": plain, "header": steps[-1]["header"]}
    views.zoom["axial"] = 1.0                    # the whole plane again, scrolled
    _frames_until_shown(ui)
    steps, plain = [], 0.0
    for _ in range(args.planes):
        slices_actions.scroll_slice(st, "axial", 1)
        steps.append(_frames_until_shown(ui))
        plain += _plain_read(fine, list(planes._planes)[-1])
    out["scroll_unzoomed"] = {
        "planes": args.planes, "frames": sum(s["frames"] for s in steps),
        "planes_read": sum(s["planes_read"] for s in steps),
        "ui_frame_ms_median": float(np.median([s["ui_frame_ms_median"] for s in steps])),
        "ui_frame_ms_max": max(s["ui_frame_ms_max"] for s in steps),
        "reader_cpu_s": sum(s["reader_cpu_s"] for s in steps),
        "plain_read_cpu_s": plain, "header": steps[-1]["header"]}
    t = time.thread_time()
    fine.voxel(fine.cursor(st))
    out["readout_voxel_cold_ms"] = 1e3 * (time.thread_time() - t)
    out["peak_rss_mb"] = _rss_mb()
    ui.release()
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
