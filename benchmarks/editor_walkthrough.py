"""The user guide's "Object distinction" walkthrough, done through the headless viewer UI.

On the shared CT (``example_ct_sm``, TotalSegmentator's test scan) the script does what a user
does in the Edit tab, with real mouse drags in the axial slice view:

1. for each of a few organs: **New object** (TotalSegmentator name and colour), **Seeds** tool,
   three short strokes on axial slices at 25 / 50 / 75 % of the organ's extent, placed where the
   organ is thickest (TotalSegmentator's labels are used only to place the strokes and to score);
2. background strokes far from every organ;
3. **Grow** (the real ``SeedGrower``), wait, screenshot of the preview; then a correction
   round: one dab where each organ grew most wrongly (background, or the organ really there)
   and one where it missed most, each followed by the live re-grow; **Accept**;
4. islands clean-up: **Keep largest** for each organ; screenshot;
5. save as ``.seg.nrrd`` with the Edit tab's Save, read it back (names and colours).

It prints the Dice of every organ (grown object vs. TotalSegmentator's mask) after the grow and
after the clean-up, and the times, and writes three screenshots::

    python3 -m benchmarks.editor_walkthrough --out docs/figures     # the user guide's figures
    python3 -m benchmarks.editor_walkthrough                        # numbers only
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # the repository: evaluation.figures

ORGANS = {1: "spleen", 2: "kidney_right", 3: "kidney_left", 5: "liver", 6: "stomach"}
SIZE = (1280, 820)


def dice(a: np.ndarray, b: np.ndarray) -> float:
    s = int(a.sum() + b.sum())
    return 2.0 * int((a & b).sum()) / s if s else 1.0


def stroke_slices(mask: np.ndarray) -> list[tuple[int, tuple[int, int], tuple[int, int]]]:
    """(z, start (i, j), end (i, j)) of three short strokes of an organ: on the axial slices at
    25 / 50 / 75 % of its z-extent, through the point deepest inside it, 2 voxels each way."""
    from scipy import ndimage as ndi

    zs = np.nonzero(mask.any(axis=(0, 1)))[0]
    out = []
    for q in (0.25, 0.5, 0.75):
        z = int(zs[round(q * (len(zs) - 1))])
        depth = ndi.distance_transform_edt(mask[:, :, z])
        i, j = np.unravel_index(int(np.argmax(depth)), depth.shape)
        r = min(2, max(int(depth.max()) - 1, 0))
        out.append((z, (i - r, j), (i + r, j)))
    return out


def background_strokes(truth: np.ndarray, body: np.ndarray, n: int = 40, seed: int = 0):
    """``n`` one-voxel strokes on axial slices, at least 6 voxels from every labelled voxel,
    half inside the body, half outside."""
    from scipy import ndimage as ndi

    far = ndi.distance_transform_edt(truth == 0) > 6
    rng = np.random.default_rng(seed)
    picks = []
    for inside in (True, False):
        cand = np.argwhere(far & (body == inside))
        for k in rng.choice(len(cand), size=n // 2, replace=False):
            i, j, z = cand[k]
            picks.append((int(z), (int(i), int(j)), (int(i), int(j))))
    return picks


def scores_of(lab, organ_of, truth, ts_lut):
    """Dice per organ name: the grown object vs TotalSegmentator's mask."""
    return {ts_lut.entries[v].name: dice(lab == organ_of[ts_lut.entries[v].name], truth == v)
            for v in ORGANS}


def corrections(grown, truth, v, value, value_of):
    """Up to two dabs for organ ``v`` (grown as ``value``): at the deepest point of its largest
    wrongly grown piece (a background dab, or one for the organ that is really there) and of
    its largest missed piece (a dab for ``value``).  Yields (z, (i, j), seed value)."""
    from scipy import ndimage as ndi
    from tagcast.viewer.editor.state import BACKGROUND_SEED

    mine = grown == value
    for wrong, is_miss in (((mine & (truth != v)), False), ((~mine & (truth == v)), True)):
        comp, n = ndi.label(wrong)
        if n == 0:
            continue
        big = comp == (1 + int(np.argmax(np.bincount(comp.ravel())[1:])))
        if big.sum() < 20:
            continue
        depth = ndi.distance_transform_edt(big)
        i, j, z = np.unravel_index(int(np.argmax(depth)), depth.shape)
        t = int(truth[i, j, z])
        seed = value if is_miss else value_of.get(t, BACKGROUND_SEED)
        yield int(z), (int(i), int(j)), seed


def slice_xy(ui, view, ijk):
    from tagcast.model import slices

    r = ui.frame_ui.slice_rects[view]
    shape = ui.state.volume.data.shape[:3]
    row, col = slices.voxel_to_slice(view, ijk, shape)
    rows, cols = slices.shape_of(shape, view)
    return r.x + (col + 0.5) / cols * r.w, r.y + (row + 0.5) / rows * r.h


def draw_stroke(ui, z, a, b):
    """Put the axial plane at ``z`` and drag from voxel ``a`` to ``b`` in the axial view."""
    from tagcast.viewer.actions import slices as slices_actions

    slices_actions.set_cursor(ui.state, (a[0], a[1], z))
    ui.frame()
    x0, y0 = slice_xy(ui, "axial", (a[0], a[1], z))
    x1, y1 = slice_xy(ui, "axial", (b[0], b[1], z))
    ui.drag(x0, y0, x1, y1, steps=4)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=None, help="folder for the three screenshots")
    ap.add_argument("--relief-sigma", type=float, default=None,
                    help="pass this relief_sigma to SeedGrower (default: the grower's own)")
    ap.add_argument("--method", default=None, help="the Edit tab's grow method (default: the "
                    "default method), e.g. auto")
    args = ap.parse_args()
    from evaluation.figures import load_real_ct, real_ct_available, save_png

    if not real_ct_available():
        print("the shared TotalSegmentator scans are not here; nothing to do")
        return 0
    from tagcast.io import load_labels
    from tagcast.model.state import ViewerState
    from tagcast.viewer.actions import camera, render_settings, scene
    from tagcast.viewer.actions import lut as lut_actions
    from tagcast.viewer.actions import slices as slices_actions
    from tagcast.viewer.editor import grow_preview, seeds
    from tagcast.viewer.editor import state as es
    from tagcast.viewer.headless_ui import HeadlessUI

    vol, truth_lab, ts_lut = load_real_ct()
    truth = truth_lab.original()
    st = ViewerState()
    scene.load_scene(st, vol)                    # the CT alone: New object makes the labels
    render_settings.set_setting(st, context=True)          # the CT faintly in 3D while seeding
    camera.set_view(st, "anterior")
    st.camera.orbit(25.0, 20.0)                    # a little from the left and above
    st.camera.zoom_by(1.8)
    ui = HeadlessUI(st, SIZE)
    panel = ui.frame_ui.panel
    if args.relief_sigma is not None:
        import functools

        from tagcast.segmentation.grow import SeedGrower

        panel.tabs["Edit"].grower_factory = functools.partial(SeedGrower,
                                                              relief_sigma=args.relief_sigma)
    if args.method is not None:
        seeds.set_grow_method(st, args.method)     # as the Edit tab's method list sets it
    panel.tab = "Edit"
    ui.frame()
    ui.frame()
    t0 = time.perf_counter()
    ui.click_widget("edit:tool:seeds")
    es.set_brush(st, radius_mm=4.5)            # a 3×3 disc at 3 mm voxels
    n_strokes = 0
    for v, name in ORGANS.items():
        ui.click_widget("edit:new")
        new = st.editor.value
        e = ts_lut.entries[v]
        lut_actions.rename(st, new, e.name, merge=False)
        lut_actions.set_colour(st, new, e.rgba, merge=False)
        seeds.set_seed_value(st, new)
        for z, a, b in stroke_slices(truth == v):
            draw_stroke(ui, z, a, b)
            n_strokes += 1
    body = vol.data > -500
    seeds.set_seed_value(st, es.BACKGROUND_SEED)
    for z, a, b in background_strokes(truth, body):
        draw_stroke(ui, z, a, b)
        n_strokes += 1
    t_strokes = time.perf_counter() - t0
    n_fix = [0]
    organ_of = {st.lut.entries[v].name: v for v in st.object_values()}
    mid = {v: int(np.median(np.nonzero((truth == v).any(axis=(0, 1)))[0])) for v in ORGANS}
    slices_actions.set_cursor(st, (vol.data.shape[0] // 2, vol.data.shape[1] // 2, mid[5]))
    shots = {"seeds": ui.frame()}

    render_settings.set_setting(st, context=False)         # only the grown objects from here on
    t1 = time.perf_counter()
    ui.click_widget("edit:grow")
    job = st.editor.job
    if job is None:
        print(f"grow did not start: {st.error}")
        return 1
    job.wait(600)
    ui.frame()
    t_grow = time.perf_counter() - t1
    if not grow_preview.active(st):
        print(f"grow failed: {st.error or job.error}")
        return 1
    ui.frame()
    shots["preview"] = ui.frame()
    first = scores_of(st.labels.original(), organ_of, truth, ts_lut)

    # correction round: a dab where each organ is most wrong; "update after each stroke" regrows
    t3 = time.perf_counter()
    regrows = []
    for v in ORGANS:
        for z, ijk, seed in corrections(st.labels.original(), truth, v, organ_of[ts_lut.entries[v].name],
                                        {t: organ_of[ts_lut.entries[t].name] for t in ORGANS}):
            seeds.set_seed_value(st, seed)
            draw_stroke(ui, z, ijk, ijk)
            n_fix[0] += 1
            ui.frame()                               # poll: starts the incremental re-grow
            job = st.editor.job
            t4 = time.perf_counter()
            job.wait(600)
            ui.frame()
            regrows.append(time.perf_counter() - t4)
    t_fix = time.perf_counter() - t3
    ui.click_widget("edit:accept")
    while st.editor.preview is not None and st.editor.accept_pending:
        # Accept waits for the exact grow that follows the last dab's quick re-grow
        if st.editor.job is not None:
            st.editor.job.wait(600)
        ui.frame()

    def scores():
        return scores_of(st.labels.original(), organ_of, truth, ts_lut)

    after_grow = scores()
    t2 = time.perf_counter()
    pieces_removed = 0
    for name, value in organ_of.items():
        es.set_value(st, value)
        before = int((st.labels.original() == value).sum())
        ui.click_widget("edit:keep_largest")
        pieces_removed += before - int((st.labels.original() == value).sum())
    t_islands = time.perf_counter() - t2
    after_islands = scores()
    slices_actions.set_cursor(st, (vol.data.shape[0] // 2, vol.data.shape[1] // 2, mid[5]))
    ui.frame()
    shots["islands"] = ui.frame()

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "organs.seg.nrrd"
        panel.paths["save_labels"] = str(path)
        ui.click_widget("edit:save")
        back = load_labels(str(path), like=vol)
        names = sorted(e.name for e in back.metadata["lut"].entries.values())
        same = bool((back.original() == st.labels.original()).all())

    print(f"editor walkthrough on example_ct_sm {vol.data.shape} (3 mm): {len(ORGANS)} organs, "
          f"{n_strokes} strokes (3 per organ + {n_strokes - 3 * len(ORGANS)} background)")
    print(f"{'organ':16s} {'Dice grow':>9s} {'+ corrections':>13s} {'+ islands':>9s}")
    for name in after_grow:
        print(f"{name:16s} {first[name]:9.3f} {after_grow[name]:13.3f} {after_islands[name]:9.3f}")
    print(f"{'mean':16s} {np.mean(list(first.values())):9.3f} {np.mean(list(after_grow.values())):13.3f} "
          f"{np.mean(list(after_islands.values())):9.3f}")
    print(f"{n_fix[0]} correction dabs in {t_fix:.1f} s; re-grow after each: median "
          f"{np.median(regrows):.2f} s wall (first grow {t_grow:.2f} s)")
    print(f"strokes through the UI {t_strokes:.1f} s; grow {t_grow:.2f} s wall (with the frames "
          f"around it); keep-largest on {len(organ_of)} objects {t_islands:.2f} s, "
          f"{pieces_removed} stray voxels removed")
    print(f"saved .seg.nrrd read back: same voxels {same}, names {names}")
    if st.error:
        print(f"error popup: {st.error}")
    if args.out:
        out = Path(args.out)
        for key, img in shots.items():
            p = save_png(img[..., :3], out / f"editor_walkthrough_{key}.png")
            print(f"wrote {p}")
    ui.release()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
