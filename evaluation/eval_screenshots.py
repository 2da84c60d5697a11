"""Screenshots of the viewer for the README and the user guide (the real UI, drawn headless).

The whole viewer — 3D view, slice strip and ImGui panel — is drawn by :class:`tagcast.viewer.headless_ui.HeadlessUI`
into an EGL framebuffer (the same frame code the glfw window runs), so no X server is needed.

* ``screenshot_viewer_ct.png`` — the real CT example_ct_sm with its TotalSegmentator labels
  (example scans from TotalSegmentator's test files), Objects tab;
* ``screenshot_viewer_render_tab.png`` — the same scene with the Render tab open;
* ``screenshot_viewer_demo.png`` — the embedded demo phantom (what plain ``tagcast`` shows).

It prints, per screenshot, the frame size, the share of the 3D view that shows objects and the
median frame time of the frames drawn.

    python3 -m evaluation.eval_screenshots            # 1280×800
    python3 -m evaluation.eval_screenshots --quick    # 640×400, demo 32³
"""

from __future__ import annotations

import os
import sys
import time

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np  # noqa: E402

from evaluation import figures as F  # noqa: E402


def shoot(state, size, frames: int, tab: str | None = None):
    """Draw ``frames`` frames (clicking ``tab`` first if given); (last frame, stats) of the UI."""
    from tagcast.viewer.headless_ui import HeadlessUI

    ui = HeadlessUI(state, size)
    try:
        ms = []
        img = ui.frame()
        if tab is not None:
            img = ui.click_widget(f"tab:{tab}")
        for _ in range(frames):
            t0 = time.perf_counter()
            img = ui.frame()
            ms.append((time.perf_counter() - t0) * 1e3)
        view = ui.frame_ui.view3d_pixels() if hasattr(ui.frame_ui, "view3d_pixels") else None
    finally:
        ui.release()
    shown = None
    if view is not None:
        bg = np.asarray(state.settings.background[:3]) * 255
        shown = float(np.mean(np.abs(view[..., :3].astype(int) - bg).max(-1) > 8))
    return img, {"size": list(size), "median_frame_ms": float(np.median(ms)), "view_object_share": shown}


def run(quick: bool, out_dir: str) -> dict:
    from tagcast.assets.demo import load_demo
    from tagcast.model.state import ViewerState
    from tagcast.viewer.actions import scene as scene_actions

    size = (640, 400) if quick else (1280, 800)
    frames = 2 if quick else 4
    out = {}
    jobs = []
    if F.real_ct_available():
        vol, lab, lut = F.load_real_ct()
        # the CT crop is a flat slab (30 slices of 3 mm): zoom in so it fills the view
        jobs.append(("screenshot_viewer_ct", (vol, lab, lut), None, 20.0, 25.0, 1.5))
        jobs.append(("screenshot_viewer_render_tab", (vol, lab, lut), "Render", 20.0, 25.0, 1.5))
    else:
        print(f"(real CT skipped: {F.CT_FILE} not found)")
    jobs.append(("screenshot_viewer_demo", load_demo(32 if quick else 192), None, 20.0, 10.0, 1.0))
    for name, (vol, lab, lut), tab, az, el, zoom in jobs:
        state = ViewerState()
        scene_actions.load_scene(state, vol, lab, lut.copy())  # the viewer edits its LUT in place
        state.camera.azimuth, state.camera.elevation, state.camera.zoom = az, el, zoom
        img, stats = shoot(state, size, frames, tab)
        path = F.save_png(img[..., :3], f"{out_dir}/{name}.png")
        stats["figure"] = str(path)
        out[name] = stats
    print(F.markdown_table(["screenshot", "size", "3D view showing objects", "median frame ms (wall)"],
                           [[n, "×".join(map(str, d["size"])),
                             "-" if d["view_object_share"] is None else f"{100 * d['view_object_share']:.1f} %",
                             f"{d['median_frame_ms']:.0f}"] for n, d in out.items()]))
    return out


def main(argv=None) -> int:
    args = F.parser("eval_screenshots", __doc__).parse_args(argv)
    return F.timed_main(args, lambda: {"screenshots": run(args.quick, args.out)})


if __name__ == "__main__":
    sys.exit(main())
