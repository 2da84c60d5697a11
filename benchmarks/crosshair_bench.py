"""What the crosshair readout and a click cost the UI thread in a brick-cache scene (a big
OME-Zarr whose state holds a coarse level), where both read level 0 from the file.

Opens the file as ``tagcast view`` does (the brick cache), the Slices tab open beside the axial
view maximised in a headless viewer of ``--size``, lets the level-0 plane arrive, then does what
a user does to the crosshair: clicks along the crosshair's row every ``--step`` level-0 voxels
(``HeadlessUI.click``: move, press, release — three frames), then moves the axial plane every
``--plane-step`` planes (the plane slider).  Per action it times what the UI thread spends in
the readout and the click (``crosshair_readout``, ``pick_slice``, ``finish_pick``: wall,
``time.thread_time``) and counts the file chunks read during the action; actions that read a
chunk (a chunk border crossed) are reported apart.  Four sweeps in one run, each with an empty
chunk cache: a warm-up (fills the OS page cache), the reads on the UI thread (the readout and
the click as they were before: ``FineLevels.voxel`` inside the frame — the reference), off it
(``reading…`` until the reader thread brings the chunk; the wait and the frames until the value
shows are counted), and on the UI thread again.  The line under the mouse reads off the UI
thread in every sweep (``benchmarks.hover_bench``).

    python3 -m benchmarks.crosshair_bench --zarr /tmp/bv4/real_1620x1161x1063_LPS_F_labels4.ome.zarr

The machine is shared and loaded: read the ratios of the same run, not bare wall times.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import numpy as np  # noqa: E402

from benchmarks.brick_view import add_scene_arguments, open_view, point_over, settle  # noqa: E402

WATCHED = (("tagcast.viewer.tabs.slices", "crosshair_readout"),
           ("tagcast.viewer.actions.slices", "pick_slice"),
           ("tagcast.viewer.actions.slices", "finish_pick"))


def _watch(fine) -> list:
    """Wrap the readout and the click's functions (as the frame calls them, by module
    attribute): one record per call (its name, wall and UI-thread CPU ms, chunks the UI thread
    read in it)."""
    import importlib
    import threading

    from tagcast.viewer import fine_levels

    calls = []
    ui_reads = [0]                    # chunks read on the UI (main) thread
    real_get = fine_levels._RecentChunks.get

    def get(self, reader, index):
        if threading.current_thread() is threading.main_thread() and not self.has(reader, index):
            ui_reads[0] += 1
        return real_get(self, reader, index)

    fine_levels._RecentChunks.get = get
    for module, name in WATCHED:
        mod = importlib.import_module(module)
        real = getattr(mod, name)

        def timed(*a, _real=real, _name=name, **k):
            reads = ui_reads[0]
            c, w = time.thread_time(), time.perf_counter()
            try:
                return _real(*a, **k)
            finally:
                calls.append({"name": _name, "wall_ms": 1e3 * (time.perf_counter() - w),
                              "cpu_ms": 1e3 * (time.thread_time() - c),
                              "reads": ui_reads[0] - reads})
        setattr(mod, name, timed)
    return calls


def _action(ui, fine, calls, do) -> dict:
    """Run one user action ``do()`` (its frames), then let its reads arrive: the UI thread's
    time in the watched functions during the action, the chunks read during it (any thread)
    and inside those functions (the UI thread), the frames until the readout shows a value."""
    tab = ui.frame_ui.panel.tabs["Slices"]
    del calls[:]
    reads = fine._chunks.reads
    do()
    rec = {"ui_wall_ms": sum(c["wall_ms"] for c in calls),
           "ui_cpu_ms": sum(c["cpu_ms"] for c in calls),
           "ui_max_call_ms": max((c["wall_ms"] for c in calls), default=0.0),
           "reads_in_frame": sum(c["reads"] for c in calls), "frames_to_value": 0}
    if tab.readout_pending or fine.pending_pick is not None:
        w = time.perf_counter()
        fine.wait_reads()
        rec["reader_wall_ms"] = 1e3 * (time.perf_counter() - w)
        while tab.readout_pending or fine.pending_pick is not None:
            ui.frame()
            rec["frames_to_value"] += 1
            fine.wait_reads()
    rec["reads"] = fine._chunks.reads - reads
    return rec


def _sweep(ui, fine, calls, step: int, plane_step: int) -> dict:
    from tagcast.viewer.actions import slices as slices_actions

    st = ui.state
    start = tuple(int(v) for v in fine.cursor(st))
    cy = start[1]
    clicks = [_action(ui, fine, calls, lambda x=x: ui.click(*point_over(ui, fine, x, cy)))
              for x in range(step // 2, int(fine.shape0[0]), step)]
    fine.set_cursor(st, start)
    ui.mouse(*point_over(ui, fine, start[0], start[1]))
    ui.frame()
    planes = []
    for z in range(0, int(fine.shape0[2]), plane_step):
        def move(z=z):
            slices_actions.set_plane(st, "axial", z + 1)     # the slider's 1-based plane
            ui.frame()
        planes.append(_action(ui, fine, calls, move))
    fine.set_cursor(st, start)
    return {"clicks": _summary(clicks), "plane_moves": _summary(planes),
            "all": _summary(clicks + planes)}


def _summary(rows: list) -> dict:
    def stats(sel, key):
        v = [r[key] for r in sel if key in r]
        return {"n": len(v), "median": float(np.median(v)) if v else None,
                "max": float(max(v)) if v else None}

    cross = [r for r in rows if r["reads"] > 0]
    other = [r for r in rows if r["reads"] == 0]
    return {"actions": len(rows), "crossings": len(cross),
            "chunks_read": int(sum(r["reads"] for r in rows)),
            "chunks_read_in_frame": int(sum(r["reads_in_frame"] for r in rows)),
            "crossing_ui_wall_ms": stats(cross, "ui_wall_ms"),
            "crossing_ui_cpu_ms": stats(cross, "ui_cpu_ms"),
            "crossing_reader_wall_ms": stats(cross, "reader_wall_ms"),
            "crossing_frames_to_value": stats(cross, "frames_to_value"),
            "other_ui_wall_ms": stats(other, "ui_wall_ms"),
            "actions_over_16ms_ui": sum(r["ui_wall_ms"] > 16.0 for r in rows)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_scene_arguments(p, step=48, step_help="level-0 voxels between clicks")
    p.add_argument("--plane-step", type=int, default=24, help="planes between plane moves")
    args = p.parse_args(argv)
    from tagcast.viewer.fine_levels import FineLevels

    _, fine, ui = open_view(args.zarr, args.budget, args.size)
    ui.frame_ui.panel.tab = "Slices"
    settle(ui)
    calls = _watch(fine)
    out = {"file": args.zarr, "state_level": fine.level, "level0": fine.shape0.tolist(),
           "chunks": list(fine.image[0].chunks), "size": args.size, "step": args.step,
           "plane_step": args.plane_step}
    off_thread = FineLevels.voxel_or_request
    for name, sync in (("warm_up", True), ("on_ui_thread", True), ("off_ui_thread", False),
                       ("on_ui_thread_again", True)):
        fine.forget_cached()                          # every sweep reads its chunks again
        # on the UI thread: the readout and the click as before (the read inside the frame)
        FineLevels.voxel_or_request = ((lambda self, ijk, channel: self.voxel(ijk)) if sync
                                       else off_thread)
        c = time.process_time()
        out[name] = _sweep(ui, fine, calls, args.step, args.plane_step)
        out[name]["process_cpu_s"] = time.process_time() - c
    FineLevels.voxel_or_request = off_thread
    out["load_avg"] = os.getloadavg()
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    ui.release()
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
