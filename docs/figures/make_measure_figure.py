"""Draw docs/figures/measure_ruler_stats.png: the viewer (headless) on TotalSegmentator's example
CT with a ruler across the liver in the axial view, a box's statistics, the liver's statistics
and the Slices tab's measure section.  Run: python docs/figures/make_measure_figure.py

Uses /work/shared/data/totalseg/example_ct_sm.nii.gz and example_seg.nii.gz ("example scans
from TotalSegmentator's test files"); refuses cleanly when they are absent."""

from __future__ import annotations

import os
import sys
from pathlib import Path

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

DATA = Path(os.environ.get("TAGCAST_TOTALSEG", "/work/shared/data/totalseg"))
OUT = Path(__file__).with_name("measure_ruler_stats.png")
SIZE = (1400, 900)


def main() -> int:
    ct, seg = DATA / "example_ct_sm.nii.gz", DATA / "example_seg.nii.gz"
    if not (ct.exists() and seg.exists()):
        sys.stderr.write(f"make_measure_figure: {DATA} lacks example_ct_sm/example_seg.nii.gz\n")
        return 2
    from tagcast.atomic import atomic_write_png
    from tagcast.model.state import ViewerState
    from tagcast.io import load_labels, load_volume
    from tagcast.viewer.actions import files, scene, selection, slices
    from tagcast.viewer.headless_ui import HeadlessUI

    st = ViewerState()
    vol = load_volume(ct)
    scene.load_scene(st, vol, load_labels(seg, like=vol))
    files.apply_lut_preset(st, "totalseg")
    slices.set_window_level(st, 400, 40)
    liver = 5
    selection.select(st, liver)
    lo = (st.labels.ids == st.labels.compact_of(liver)).nonzero()
    k = int(sorted(lo[2])[len(lo[2]) // 2])          # the liver's middle axial plane
    slices.set_cursor(st, (int(lo[0].mean()), int(lo[1].mean()), k))
    ui = HeadlessUI(st, SIZE)
    try:
        ui.frame_ui.panel.tab = "Slices"
        for _ in range(3):
            ui.frame()
        tools = ui.frame_ui.slice_views
        r = ui.frame_ui.slice_rects["axial"]
        # maximise the axial view: a clinician measures in a big view
        b = ui.frame_ui.slice_buttons["axial"]
        ui.click(b.x + b.w / 2, b.y + b.h / 2)
        ui.frame()
        r = ui.frame_ui.slice_rects["axial"]

        def at(fu, fv):
            return r.x + fu * r.w, r.y + fv * r.h

        ui.click_widget("tool:ruler")
        ui.drag(*at(0.12, 0.45), *at(0.45, 0.52), steps=8)
        ui.click_widget("tool:box")
        ui.drag(*at(0.22, 0.38), *at(0.34, 0.50), steps=8)
        ui.click_widget("object_stats")
        for _ in range(2):
            img = ui.frame()
        atomic_write_png(OUT, img[..., :3], force=True)
        print(f"{OUT}: ruler {tools.ruler.text}; box {tools.region.text}; "
              f"liver {tools.object_stats[1].text()}")
    finally:
        ui.release()
    return 0


if __name__ == "__main__":
    sys.exit(main())
