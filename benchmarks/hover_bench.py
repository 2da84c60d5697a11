"""What the line under the mouse costs the UI thread in a brick-cache scene (a big OME-Zarr whose
state holds a coarse level; :mod:`tagcast.viewer.hover`), where it reads level 0 from the file.

Opens the file as ``tagcast view`` does (the brick cache), shows the axial view maximised in a
headless viewer of ``--size`` (panel hidden), lets the level-0 plane arrive, then moves the mouse
across the view — a row through the crosshair, left to right, then a column, top to bottom, every
``--step`` level-0 voxels, one frame per position.  Per position it times the hover's update
(``HoverReadout.update``: the UI thread's CPU, ``time.thread_time``, the process's CPU and the
wall) and counts the file chunks read for it; positions where the mouse crossed into a chunk
not cached (reads > 0) are reported apart from the others.  Four sweeps in one run, each with
an empty chunk cache: a warm-up (fills the OS page cache), the read on the UI thread (as the
readout did before: ``FineLevels.voxel`` inside the frame — the reference), off it (the line
says ``reading…`` and the reader thread reads; the wait for it and the frames until the value
shows are counted), and on the UI thread again.

    python3 -m benchmarks.hover_bench --zarr /tmp/bv4/real_1620x1161x1063_LPS_F_labels4.ome.zarr

The machine is shared and loaded: read the CPU figures and the ratios, not bare wall times.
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


def _timed_hover(ui, fine):
    """Wrap the frame's hover update: one record per call (UI-thread CPU, process CPU, wall,
    chunks read inside it, whether it left the line waiting for a read)."""
    hover = ui.frame_ui.hover
    real = hover.update
    records = []

    def update(frame, imgui):
        reads, n = fine._chunks.reads, hover.updates
        c, p, w = time.thread_time(), time.process_time(), time.perf_counter()
        real(frame, imgui)
        records.append({"cpu_ms": 1e3 * (time.thread_time() - c),
                        "process_cpu_ms": 1e3 * (time.process_time() - p),
                        "wall_ms": 1e3 * (time.perf_counter() - w),
                        "reads": fine._chunks.reads - reads, "worked": hover.updates > n,
                        "pending": hover.pending})

    hover.update = update
    return records


def _sweep(ui, fine, records, step: int) -> list:
    """Mouse along the crosshair's row, then its column, one frame per position; where the
    line waits for a read (off the UI thread), the wait for it and the frames until it shows."""
    cx, cy = (int(v) for v in fine.cursor(ui.state)[:2])
    points = [(x, cy) for x in range(0, int(fine.shape0[0]), step)] + \
             [(cx, y) for y in range(0, int(fine.shape0[1]), step)]
    out = []
    for x, y in points:
        ui.mouse(*point_over(ui, fine, x, y))
        del records[:]
        ui.frame()
        rec = dict(records[-1]) if records else {"cpu_ms": 0.0, "process_cpu_ms": 0.0,
                                                  "wall_ms": 0.0, "reads": 0, "worked": False,
                                                  "pending": False}
        reads = fine._chunks.reads
        rec["frames_to_value"] = 1
        if rec["pending"]:
            w = time.perf_counter()
            fine.wait_reads()
            rec["reader_wall_ms"] = 1e3 * (time.perf_counter() - w)
            while ui.frame_ui.hover.pending or "reading" in ui.frame_ui.hover.text:
                ui.frame()
                rec["frames_to_value"] += 1
                fine.wait_reads()
            rec["reads"] += fine._chunks.reads - reads
        out.append(rec)
    return out


def _summary(rows: list) -> dict:
    def stats(sel, key):
        v = [r[key] for r in sel if key in r]
        return {"n": len(v), "median": float(np.median(v)) if v else None,
                "max": float(max(v)) if v else None}

    cross = [r for r in rows if r["reads"] > 0]
    other = [r for r in rows if r["reads"] == 0 and r["worked"]]
    return {"positions": len(rows), "crossings": len(cross),
            "chunks_read": int(sum(r["reads"] for r in rows)),
            "crossing_hover_cpu_ms": stats(cross, "cpu_ms"),
            "crossing_hover_process_cpu_ms": stats(cross, "process_cpu_ms"),
            "crossing_hover_wall_ms": stats(cross, "wall_ms"),
            "crossing_reader_wall_ms": stats(cross, "reader_wall_ms"),
            "crossing_frames_to_value": stats(cross, "frames_to_value"),
            "other_hover_cpu_ms": stats(other, "cpu_ms"),
            "other_hover_wall_ms": stats(other, "wall_ms"),
            "hover_over_16ms_wall": sum(r["wall_ms"] > 16.0 for r in rows)}


def _plain_chunk_reads(fine, n: int = 10) -> dict:
    """The reference, same run: zarr reading one level-0 chunk of the image and of the labels
    (what one crossing reads), ``n`` chunks along the crosshair's row, nothing cached."""
    from tagcast.io.zarr_io import LevelReader

    readers = [LevelReader(fine.image_path, level=0)]
    if fine.labels_path is not None:
        readers.append(LevelReader(fine.labels_path, level=0))
    c = readers[0].chunks
    y, z = (int(v) // 2 // n_ * n_ for v, n_ in zip(fine.shape0[1:], c[1:]))   # middle chunks
    walls, cpus = [], []
    for i in range(min(n, int(fine.shape0[0]) // c[0])):
        region = (slice(i * c[0], (i + 1) * c[0]), slice(y, y + c[1]), slice(z, z + c[2]))
        p, w = time.process_time(), time.perf_counter()
        for r in readers:
            r.read(region)
        cpus.append(1e3 * (time.process_time() - p))
        walls.append(1e3 * (time.perf_counter() - w))
    return {"n": len(walls), "process_cpu_ms_median": float(np.median(cpus)),
            "wall_ms_median": float(np.median(walls)), "wall_ms_max": float(max(walls))}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_scene_arguments(p, step=8, step_help="level-0 voxels between mouse positions")
    args = p.parse_args(argv)
    from tagcast.viewer.fine_levels import VOXEL_CHUNK_BYTES, _RecentChunks

    st, fine, ui = open_view(args.zarr, args.budget, args.size)
    st.panel_visible = False
    settle(ui)
    records = _timed_hover(ui, fine)
    out = {"file": args.zarr, "state_level": fine.level, "level0": fine.shape0.tolist(),
           "chunks": list(fine.image[0].chunks), "image_dtype": str(fine.image[0].dtype),
           "size": args.size, "step": args.step}
    off_thread = fine.cached_voxel
    for name, sync in (("warm_up", True), ("on_ui_thread", True), ("off_ui_thread", False),
                       ("on_ui_thread_again", True)):
        fine._chunks = _RecentChunks(VOXEL_CHUNK_BYTES)   # every sweep reads its chunks again
        fine._voxels.clear()
        # on_ui_thread: the readout before it moved off the UI thread (the read in the frame)
        fine.cached_voxel = fine.voxel if sync else off_thread
        out[name] = _summary(_sweep(ui, fine, records, args.step))
    out["plain_chunk_read"] = _plain_chunk_reads(fine)
    out["load_avg"] = os.getloadavg()
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    ui.release()
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
