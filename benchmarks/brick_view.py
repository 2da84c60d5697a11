"""What the brick-cache benchmarks (:mod:`benchmarks.crosshair_bench`,
:mod:`benchmarks.hover_bench`) share: a big OME-Zarr opened as ``tagcast view`` opens it (the
brick cache, the state at a coarse level) in a headless viewer with the axial view maximised,
the frames until its level-0 plane has arrived, and the window point over a level-0 voxel."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")


def add_scene_arguments(p, *, step: int, step_help: str) -> None:
    """``--zarr``, ``--budget``, ``--size`` and ``--step`` (default ``step``) on parser ``p``."""
    p.add_argument("--zarr", required=True)
    p.add_argument("--budget", type=float, default=1024.0, help="--gpu-budget, MB (default 1024)")
    p.add_argument("--size", default="1280x800")
    p.add_argument("--step", type=int, default=step, help=step_help)


def open_view(zarr: str, budget_mb: float, size: str):
    """``(state, fine levels, headless UI)`` of ``zarr`` in a window of ``size`` (``WxH``), the
    axial view maximised; SystemExit with the reason when the file is not drawn through the
    brick cache at a coarse level with this budget (nothing would be read at level 0)."""
    from tagcast.model.state import ViewerState
    from tagcast.scene_open import open_scene
    from tagcast.viewer.actions import scene as scene_actions
    from tagcast.viewer.fine_levels import fine_levels
    from tagcast.viewer.headless_ui import HeadlessUI

    w, h = (int(v) for v in size.split("x"))
    st = ViewerState()
    scene_actions.show_opened(st, open_scene(zarr, budget_mb=budget_mb, brick_cache=True))
    fine = fine_levels(st)
    if fine is None:
        raise SystemExit(f"{zarr}: not drawn through the brick cache at a coarse level "
                         "with this --budget (nothing read at level 0)")
    ui = HeadlessUI(st, (w, h))
    ui.frame_ui.slice_views.maximised = "axial"
    return st, fine, ui


def settle(ui, limit: int = 400) -> int:
    """Frames until no slice plane read is pending (at most ``limit``): how many it took."""
    planes = ui.frame_ui.slice_planes
    for n in range(1, limit + 1):
        ui.frame()
        if planes.pending == 0:
            return n
        planes.wait()
    return limit


def point_over(ui, fine, x, y):
    """The window point over level-0 voxel (x, y) of the maximised axial view."""
    w, h = (int(fine.coarse_shape[n]) * fine.factor for n in (0, 1))
    r = ui.frame_ui.slice_rects["axial"]
    return r.x + (w - 1 - x + 0.5) / w * r.w, r.y + (h - 1 - y + 0.5) / h * r.h
