"""Standard ray casting vs tagged rendering, side by side (the paper's Figs. 23–25 and 27).

For the real CT (example_ct_sm + example_seg, TotalSegmentator class names; example scans from
TotalSegmentator's test files) and for the embedded demo phantom, one figure each:

* columns: ``baseline`` (trilinear intensity through one global CT transfer function — standard
  ray casting), ``rgba`` (interpolated LUT colours: standard ray casting of the label volume),
  ``nearest``, ``snap`` (the paper) and ``membership``;
* rows: all objects / full view, all objects / magnified (an anterior camera zoomed on a voxel where two
  organs touch, with the volume in front of that voxel cut away by the clip box), focus subset (liver + kidneys) / full, focus subset / magnified.  In the focus
  rows the ``baseline`` column uses a soft-tissue window TF — the best a global TF can do to
  isolate those organs.

A third figure, ``beyond_the_paper.png``, shows what tagcast adds (context through the TF,
per-object render modes, the cost heat map with and without brick skipping).

It prints, per dataset and row, each mode's CPU ms per frame and the share of object pixels whose
colour differs visibly (> 10/255 in a channel) from ``snap`` (where ``membership`` differs, 3-object cells decided differently).

    python3 -m evaluation.eval_raycast_vs_tagged            # 320×320 panels, demo 192³
    python3 -m evaluation.eval_raycast_vs_tagged --quick    # 64×64, demo 32³
"""

from __future__ import annotations

import sys

import numpy as np

from evaluation import figures as F

MODES = ("baseline", "rgba", "nearest", "snap", "membership")


def soft_tissue_tf(lo: float, hi: float):
    """A global TF windowed on enhanced soft tissue (≈ 40–250 HU), everything else transparent."""
    pts = [(lo, 0, 0, 0, 0), (20, 0, 0, 0, 0), (60, 0.75, 0.35, 0.25, 0.12), (150, 0.85, 0.55, 0.3, 0.2),
           (250, 0.9, 0.7, 0.4, 0.2), (300, 0, 0, 0, 0), (hi, 0, 0, 0, 0)]
    return [tuple(float(v) for v in p) for p in pts if lo <= p[0] <= hi]


def differs(a: np.ndarray, b: np.ndarray, tol: int = 10) -> np.ndarray:
    """(H, W) bool: the RGB of two frames differ by more than ``tol`` 8-bit steps in some channel."""
    return np.any(np.abs(a[..., :3].astype(np.int16) - b[..., :3].astype(np.int16)) > tol, axis=-1)


def scenes(quick: bool):
    """(name, title, volume, labels, lut, focus values, contact pairs) for each dataset present."""
    from tagcast.assets.demo import load_demo

    out = []
    if F.real_ct_available():
        vol, lab, lut = F.load_real_ct()
        out.append(("ct", "real CT (example_ct_sm + example_seg; " + F.ATTRIBUTION + ")",
                    vol, lab, lut, [5, 2, 3], [([5], [2]), ([5], [3]), ([2, 3], None)]))
    else:
        print(f"(real CT skipped: {F.CT_FILE} not found)")
    vol, lab, lut = load_demo(32 if quick else 192)
    out.append(("demo", f"demo phantom {vol.data.shape[0]}³", vol, lab, lut, [14, 17, 18],
                [([14], [18]), ([14], [17]), ([17, 18], None)]))
    return out


def aim(labels, pairs):
    """Voxel index where the first touching pair of objects meets (None: no pair touches)."""
    present = set(int(v) for v in labels.values[1:])
    for a, b in pairs:
        if b is None:
            b = [v for v in present if v not in a]
        if not set(a) & present or not set(b) & present:
            continue
        p = F.contact_voxel(labels, a, b)
        if p is not None:
            return p
    return None


def run(quick: bool, out_dir: str) -> dict:
    from tagcast.model.camera import OrbitCamera
    from tagcast.model.render_settings import RenderSettings

    size = (64, 64) if quick else (320, 320)
    zoom = 3.0 if quick else 4.0
    results = {"size": list(size), "zoom": zoom, "datasets": {}}
    for name, title, vol, lab, lut, focus, pairs in scenes(quick):
        lo, hi = vol.value_range()
        ct_tf = F.ct_transfer_function(lo, hi)
        st_tf = soft_tissue_tf(lo, hi)
        full = OrbitCamera.framing(vol.affine, vol.data.shape, azimuth=20.0, elevation=25.0)
        # magnified: anterior camera zoomed on the contact voxel, volume cut away in front of it
        # (clip box), so the cut face shows the organs where they touch
        contact = aim(lab, pairs)
        close = OrbitCamera.framing(vol.affine, vol.data.shape, azimuth=0.0, elevation=0.0, zoom=zoom)
        cut = {}
        if contact is not None:
            close.target = F.voxel_to_ras(lab, contact)
            ny = vol.data.shape[1]
            cut = {"clip_max": (1.0, min((contact[1] + 0.5) / ny, 1.0), 1.0)}
        focus_lut = lut.copy()
        focus_lut.set_focus([v for v in focus if v in lut.entries])
        for v in focus:
            if v in focus_lut.entries:  # focus subset drawn a little more opaque
                e = focus_lut.entry(v)
                focus_lut.update(v, rgba=e.rgba[:3] + (max(e.rgba[3], 0.6),))
        r = F.OffscreenRenderer(vol, lab, size)
        rows = {"all objects": (lut, ct_tf), "focus: " + ", ".join(
            focus_lut.entry(v).name for v in focus if v in focus_lut.entries): (focus_lut, st_tf)}
        panels, table = [], {}
        try:
            for row, (row_lut, tf) in rows.items():
                for view, cam, clip in (("full", full, {}), ("magnified", close, cut)):
                    imgs, ms = {}, {}
                    for mode in MODES:
                        s = RenderSettings(mode=mode, transfer_function=tf if mode == "baseline" else None, **clip)
                        r.frame(cam, row_lut, s)  # warm-up (program compile, uploads)
                        imgs[mode] = r.frame(cam, row_lut, s)
                        ms[mode] = r.last_stats.cpu_ms
                    obj = np.any(imgs["snap"][..., :3] > 0, axis=-1) | np.any(imgs["membership"][..., :3] > 0, axis=-1)
                    n_obj = max(int(obj.sum()), 1)
                    # "differs" = some channel off by more than 10/255 (a visible difference)
                    diff = {m: 100.0 * np.count_nonzero(differs(imgs[m], imgs["snap"]) & obj) / n_obj
                            for m in ("rgba", "nearest", "membership")}
                    key = f"{row} / {view}"
                    table[key] = {"cpu_ms": ms, "pct_object_pixels_differing_from_snap": diff}
                    for mode in MODES:
                        cap = mode if not (mode == "baseline" and row != "all objects") else "baseline (soft-tissue TF)"
                        short = "all objects" if row == "all objects" else "focus subset"
                        panels.append((imgs[mode][..., :3], f"{cap}\n{short} · {view}"))
        finally:
            r.release()
        fig = F.image_grid(panels, ncols=len(MODES), title=f"Standard ray casting vs tagged rendering — {title}",
                           footnote=f"{size[0]}×{size[1]} px per panel, step 1 voxel, shading on; magnified = "
                                    f"anterior camera, zoom {zoom:g}, on a voxel where two focus organs touch, volume "
                                    f"cut away in front of it; {list(rows)[1]}",
                           panel_inches=2.4)
        path = F.save_png(fig, f"{out_dir}/raycast_vs_tagged_{name}.png", dpi=120)
        results["datasets"][name] = {"title": title, "shape": list(vol.data.shape), "rows": table,
                                     "contact_voxel": None if contact is None else [int(v) for v in contact],
                                     "figure": str(path)}
        print(f"\n### {title}, {size[0]}×{size[1]} px → {path}\n")
        print(F.markdown_table(
            ["row / view"] + [f"{m} ms" for m in MODES] + ["rgba≠snap %", "nearest≠snap %", "membership≠snap %"],
            [[k] + [f"{v['cpu_ms'][m]:.0f}" for m in MODES]
             + [f"{v['pct_object_pixels_differing_from_snap'][m]:.2f}" for m in ("rgba", "nearest", "membership")]
             for k, v in table.items()]))
    results["beyond"] = beyond_the_paper(quick, out_dir)
    return results


def beyond_the_paper(quick: bool, out_dir: str) -> dict:
    """What tagcast adds to the paper, on the demo: context, per-object modes, skipping's cost view.

    Panels: focus subset alone (snap); the same with the anonymous tissue as faint context
    through the CT transfer function; per-object modes (liver ``iso``, aorta ``mip``, kidneys
    ``contour``, spine ``dvr``); the cost heat map (samples per pixel) without and with brick
    skipping.  Prints CPU ms and samples per pixel with and without skipping.
    """
    from tagcast.model.camera import OrbitCamera
    from tagcast.model.render_settings import RenderSettings
    from tagcast.assets.demo import load_demo

    size = (64, 64) if quick else (320, 320)
    vol, lab, lut = load_demo(32 if quick else 192)
    lo, hi = vol.value_range()
    cam = OrbitCamera.framing(vol.affine, vol.data.shape, azimuth=20.0, elevation=15.0)
    focus = lut.copy()
    focus.set_focus([14, 17, 18, 13, 6])
    modes = focus.copy()
    for v, m in ((14, "iso"), (13, "mip"), (17, "contour"), (18, "contour"), (6, "dvr")):
        modes.update(v, mode=m)
    r = F.OffscreenRenderer(vol, lab, size)
    r.renderer.measure_samples = True
    panels, out = [], {}
    try:
        jobs = (("liver, kidneys, aorta, spine (snap)", focus, {}),
                ("+ context through the CT TF", focus, {"context": True, "context_opacity": 0.3,
                                                        "transfer_function": F.ct_transfer_function(lo, hi)}),
                ("per-object modes: liver iso, aorta mip,\nkidneys contour, spine dvr", modes, {}),
                ("cost heat map, no skipping", focus, {"cost_view": True, "skip": False}),
                ("cost heat map, brick skipping", focus, {"cost_view": True, "skip": True}))
        for caption, lut_, kw in jobs:
            s = RenderSettings(mode="snap", **kw)
            r.frame(cam, lut_, s)
            img = r.frame(cam, lut_, s)
            st = r.last_stats
            spp = st.samples / (size[0] * size[1])
            out[caption.replace("\n", " ")] = {"cpu_ms": st.cpu_ms, "samples_per_pixel": spp}
            panels.append((img[..., :3], f"{caption}\n{st.cpu_ms:.0f} ms CPU, {spp:.0f} samples/px"))
    finally:
        r.release()
    fig = F.image_grid(panels, ncols=5, title=f"Beyond the paper — demo {vol.data.shape[0]}³, {size[0]}×{size[1]} px",
                       panel_inches=2.4)
    path = F.save_png(fig, f"{out_dir}/beyond_the_paper.png", dpi=120)
    print(f"\n### beyond the paper (demo {vol.data.shape[0]}³, {size[0]}×{size[1]}) → {path}\n")
    print(F.markdown_table(["panel", "CPU ms", "samples/pixel"],
                           [[k, f"{v['cpu_ms']:.0f}", f"{v['samples_per_pixel']:.1f}"] for k, v in out.items()]))
    return {"panels": out, "figure": str(path)}


def main(argv=None) -> int:
    args = F.parser("eval_raycast_vs_tagged", __doc__).parse_args(argv)
    return F.timed_main(args, lambda: run(args.quick, args.out))


if __name__ == "__main__":
    sys.exit(main())
