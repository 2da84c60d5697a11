"""What one Segment-editor edit costs at N³, next to the whole-volume way in the same run.

Rows (CPU seconds of this process; the machine is shared, CPU time is the steadier figure):

* **stroke**: a 20-dab paint stroke (radius 5 mm, 1 mm voxels) through ``tools.paint_stroke``
  — brush masks, in-place paint, one region undo step — vs the reference: the same dabs on a
  copy of the labels handed to ``scene_actions.replace_labels`` (compaction + a whole-volume undo
  step), which is what editing cost before the editor;
* **upload**: the stroke's boxes through ``VolumeRenderer.set_labels(labels, box)`` vs a full
  ``set_labels`` (headless EGL; bytes sent to the ID texture);
* **undo memory**: bytes the history keeps for the stroke vs for the whole-volume step;
* **islands**: ``split_islands`` / ``keep_largest`` on an object of ~N³/8 voxels in 40 pieces;
* with ``--ui``: a paint drag through the headless UI, median CPU ms per frame, region upload
  vs every frame forced to a full upload.

    python3 -m benchmarks.editor_bench            # 256³
    python3 -m benchmarks.editor_bench --n 64     # seconds
    python3 -m benchmarks.editor_bench --ui       # + a paint drag through the headless UI
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import numpy as np


def scene(n: int):
    from tagcast.model.labels import labels_from_array
    from tagcast.model.lut import LookupTable
    from tagcast.model.state import ViewerState
    from tagcast.model.volume import Volume
    from tagcast.viewer.actions import scene as scene_actions

    rng = np.random.default_rng(0)
    data = rng.normal(40, 20, (n, n, n)).astype(np.int16)
    lab = np.zeros((n, n, n), np.uint8)
    lab[: n // 2, : n // 2, : n // 2] = 1
    g = n // 8
    for c in rng.integers(g, n - g, (40, 3)):           # object 2: 40 scattered cubes
        lab[c[0] - g // 4:c[0] + g // 4, c[1] - g // 4:c[1] + g // 4, c[2] - g // 4:c[2] + g // 4] = 2
    affine = np.eye(4)
    st = ViewerState()
    labels = labels_from_array(lab, affine=affine, spacing=(1.0, 1.0, 1.0))
    scene_actions.load_scene(st, Volume(data, (1.0, 1.0, 1.0), affine), labels,
                       LookupTable.for_values(labels.values))
    return st


def cpu(fn):
    t0, w0 = time.process_time(), time.perf_counter()
    out = fn()
    return time.process_time() - t0, time.perf_counter() - w0, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=256)
    ap.add_argument("--ui", action="store_true", help="also time a paint drag in the headless UI")
    args = ap.parse_args()
    n = args.n
    from tagcast.model import label_edits as le
    from tagcast.model.labels import labels_from_array
    from tagcast.viewer.actions import scene as scene_actions
    from tagcast.viewer.actions import undo as undo_actions
    from tagcast.viewer.editor import history, islands, tools
    from tagcast.viewer.editor import state as es

    st = scene(n)
    pts = [(n // 4 + i, n // 2, n // 2) for i in range(20)]
    tools.set_tool(st, "paint")
    es.set_value(st, 1)
    es.set_brush(st, radius_mm=5.0)
    rev = st.labels_revision
    c_stroke, w_stroke, edit = cpu(lambda: tools.paint_stroke(st, pts, plane_axis=2))
    boxes = history.regions_since(st, rev)

    def whole_volume_way():
        arr = st.labels.original().copy()
        for p in pts:
            le.paint(arr, le.brush_mask(arr.shape, p, radius_mm=5.0, spacing=(1, 1, 1), plane_axis=2), 2)
        new = labels_from_array(arr, affine=st.labels.affine, spacing=st.labels.spacing)
        scene_actions.replace_labels(st, new, st.lut, "paint (whole volume)")
        return new

    c_ref, w_ref, _ = cpu(whole_volume_way)
    region_bytes = edit.before.nbytes + edit.after.nbytes
    full_bytes = st.labels.ids.nbytes * 2
    undo_actions.undo(st)

    rows = [("stroke, 20 dabs r=5 mm", c_stroke, w_stroke, c_ref, w_ref)]
    up = upload_rows(st, boxes)
    rows += up
    for name, fn in (("split_islands (40 pieces)", lambda: islands.split_islands(st, 2, background=False)),
                     ("keep_largest", lambda: (undo_actions.undo(st), islands.keep_largest(st, 2, background=False)))):
        c, w, _ = cpu(fn)
        rows.append((name, c, w, None, None))
    print(f"editor_bench at {n}³ ({st.labels.ids.nbytes / 2**20:.0f} MB of IDs)")
    print(f"{'operation':34s} {'cpu s':>8s} {'wall s':>8s} {'ref cpu s':>10s} {'ref wall':>9s} {'cpu ratio':>9s}")
    for name, c, w, rc, rw in rows:
        ratio = f"{c / rc:9.3f}" if rc else f"{'':>9s}"
        rcs = f"{rc:10.3f}" if rc is not None else f"{'':>10s}"
        rws = f"{rw:9.3f}" if rw is not None else f"{'':>9s}"
        print(f"{name:34s} {c:8.3f} {w:8.3f} {rcs} {rws} {ratio}")
    print(f"undo memory of the stroke: {region_bytes / 1e3:.1f} kB (region step) vs "
          f"{full_bytes / 1e6:.1f} MB (whole-volume step, before + after)")
    if args.ui:
        ui_rows(n)


def ui_rows(n: int, frames: int = 12) -> None:
    """Frames of a paint drag in the axial view of the headless UI (960×640): median CPU ms per
    drag frame with the region upload, and with every frame forced to a full upload."""
    from tagcast.viewer.editor import history

    region = drag_cpu_ms(n, frames)
    keep = history.regions_since
    history.regions_since = lambda state, rev: None   # the frame then uploads everything
    try:
        full = drag_cpu_ms(n, frames)
    finally:
        history.regions_since = keep
    print(f"paint drag in the headless UI at {n}³, median CPU ms per frame: "
          f"{region:.0f} (region upload) vs {full:.0f} (full upload)")


def drag_cpu_ms(n: int, frames: int) -> float:
    """Median CPU ms of the frames of one paint drag across the axial view."""
    from tagcast.model import slices
    from tagcast.viewer.actions import render_settings
    from tagcast.viewer.editor import state as es
    from tagcast.viewer.editor import tools
    from tagcast.viewer.headless_ui import HeadlessUI

    st = scene(n)
    render_settings.set_setting(st, shading=False)
    ui = HeadlessUI(st, (960, 640))
    try:
        ui.frame()
        tools.set_tool(st, "paint")
        es.set_value(st, 1)
        ui.frame()
        r = ui.frame_ui.slice_rects["axial"]
        shape = st.labels.ids.shape
        rows, cols = slices.shape_of(shape, "axial")
        ends = []
        for i in (n // 4, n // 2):
            row, col = slices.voxel_to_slice("axial", (i, n // 2, int(st.cursor[2])), shape)
            ends.append((r.x + (col + 0.5) / cols * r.w, r.y + (row + 0.5) / rows * r.h))
        ui.clock = type(ui.clock)()
        ui.drag(*ends[0], *ends[1], steps=frames)
        summary = ui.clock.summary()
        return summary["median_drag_cpu_ms"] or summary["median_cpu_ms"]
    finally:
        ui.release()


def upload_rows(st, boxes):
    """Region upload of the stroke's boxes vs a full upload (None when there is no EGL)."""
    try:
        import moderngl
        from tagcast.renderer.renderer import VolumeRenderer

        ctx = moderngl.create_standalone_context(backend="egl")
    except Exception as err:  # noqa: BLE001 - no GL here: the row says so
        print(f"(no upload rows: {err})")
        return []
    r = VolumeRenderer(ctx)
    r.set_volume(st.volume, st.labels)
    r.set_labels(st.labels, boxes[0])      # warm-up: numba compiles the occupancy kernel once
    r.set_labels(st.labels)
    counts = r.upload_counts["ids"]
    b0 = counts["bytes"]
    c_reg, w_reg, _ = cpu(lambda: [r.set_labels(st.labels, b) for b in boxes])
    b1 = counts["bytes"]
    ctx.finish()
    c_full, w_full, _ = cpu(lambda: r.set_labels(st.labels))
    ctx.finish()
    b2 = counts["bytes"]
    print(f"ID texture bytes: region upload {b1 - b0:,} ({len(boxes)} boxes) vs full {b2 - b1:,}")
    r.release()
    ctx.release()
    return [("upload: stroke boxes vs full", c_reg, w_reg, c_full, w_full)]


if __name__ == "__main__":
    main()
