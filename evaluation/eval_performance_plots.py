"""Performance plots: render cost per mode with and without skipping, and segmentation time.

1. ``performance_render.png`` — CPU milliseconds per frame (process CPU time of the draw incl.
   ``glFinish``: llvmpipe renders on CPU threads, so this is the stable figure on a shared machine;
   wall time is about CPU/2 on 2 idle cores) of every sampling mode, with and without ID-based
   brick skipping, against the number of visible objects of the demo phantom (nested random
   subsets of its organs, fixed seed).  ``baseline`` (intensity + global TF) does not depend on
   the objects and is drawn as a reference line.  Also samples per pixel (the work skipping saves).
2. ``performance_segmentation.png`` — :func:`segmentation.segment` wall time against volume size
   (the demo phantom at several grid sizes, k = 6), stacked by phase, plus the real CT as a point.

Sizes: demo 192³ and 512×512 pixels, median of 3 frames after one warm-up frame (``--quick``: 32³,
64×64, 1 frame); segmentation at 32³…256³ (``--quick``: 16³ and 24³).  Run it on an otherwise
quiet machine; it takes a few minutes on 2 cores.

    python3 -m evaluation.eval_performance_plots
    python3 -m evaluation.eval_performance_plots --quick
"""

from __future__ import annotations

import sys
import time

import numpy as np

from evaluation import figures as F

TAGGED = ("rgba", "nearest", "snap", "membership")


def object_counts(n_objects: int) -> list[int]:
    """1, 2, 4, … up to all objects."""
    counts, c = [], 1
    while c < n_objects:
        counts.append(c)
        c *= 2
    return counts + [n_objects]


def render_costs(quick: bool) -> dict:
    from tagcast.model.camera import OrbitCamera
    from tagcast.model.render_settings import RenderSettings
    from tagcast.assets.demo import load_demo

    shape, size, frames = (32, (64, 64), 1) if quick else (192, (512, 512), 3)
    vol, lab, lut = load_demo(shape)
    values = [int(v) for v in lab.values[1:] if int(v) in lut.entries]
    order = list(np.random.default_rng(0).permutation(values))
    cam = OrbitCamera.framing(vol.affine, vol.data.shape, azimuth=20.0, elevation=15.0)
    r = F.OffscreenRenderer(vol, lab, size)
    rows = []

    def timed(lut_, settings):
        r.renderer.measure_samples = True
        r.frame(cam, lut_, settings)            # warm-up + sample counts
        st = r.last_stats
        r.renderer.measure_samples = False
        ms = []
        for _ in range(frames):
            r.frame(cam, lut_, settings)
            ms.append(r.last_stats.cpu_ms)
        return float(np.median(ms)), st.samples / (size[0] * size[1]), st.skipped_fraction

    try:
        base_ms, base_spp, _ = timed(lut, RenderSettings(mode="baseline"))
        for count in object_counts(len(order)):
            sub = lut.copy()
            sub.set_focus(order[:count])
            for mode in TAGGED:
                for skip in (False, True):
                    ms, spp, skipped = timed(sub, RenderSettings(mode=mode, skip=skip))
                    rows.append({"objects": count, "mode": mode, "skip": skip, "cpu_ms": ms,
                                 "samples_per_pixel": spp, "skipped_fraction": skipped})
    finally:
        r.release()
    return {"shape": list(vol.data.shape), "size": list(size), "frames": frames, "baseline_cpu_ms": base_ms,
            "baseline_samples_per_pixel": base_spp, "order": [int(v) for v in order], "rows": rows}


def segmentation_times(quick: bool) -> dict:
    from tagcast.assets.demo import load_demo
    from tagcast.segmentation import segment

    sizes = (16, 24) if quick else (32, 64, 96, 128, 192, 256)
    segment(np.random.default_rng(0).random((12, 12, 12)), k=3)  # numba kernels compiled / loaded
    rows = []
    for n in sizes:
        vol, _, _ = load_demo(n)
        t0 = time.perf_counter()
        res = segment(vol.data, k=6, spacing=vol.spacing)
        rows.append({"size": n, "voxels": int(np.prod(vol.data.shape)), "seconds": time.perf_counter() - t0,
                     "phases": dict(res.report.phase_seconds), "objects": len(res.objects)})
    ct = None
    if F.real_ct_available() and not quick:
        from tagcast.io import load_volume

        vol = load_volume(str(F.CT_FILE))
        t0 = time.perf_counter()
        res = segment(vol.data, k=6, spacing=vol.spacing)
        ct = {"shape": list(vol.data.shape), "voxels": int(np.prod(vol.data.shape)),
              "seconds": time.perf_counter() - t0, "phases": dict(res.report.phase_seconds)}
    return {"rows": rows, "real_ct": ct}


def plot_render(res: dict, path: str):
    plt = F.pyplot()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 4.2))
    colours = dict(zip(TAGGED, ("tab:red", "tab:green", "tab:blue", "tab:purple")))
    for mode in TAGGED:
        for skip in (False, True):
            rows = [r for r in res["rows"] if r["mode"] == mode and r["skip"] == skip]
            kw = dict(color=colours[mode], marker="o" if skip else "x", ls="-" if skip else "--",
                      label=f"{mode}{' + skip' if skip else ''}")
            ax.plot([r["objects"] for r in rows], [r["cpu_ms"] for r in rows], **kw)
            ax2.plot([r["objects"] for r in rows], [r["samples_per_pixel"] for r in rows], **kw)
    for a in (ax, ax2):
        a.set_xscale("log", base=2)
        a.set_xlabel("visible objects")
        a.grid(alpha=0.3)
    ax.axhline(res["baseline_cpu_ms"], color="k", ls=":", label="baseline (intensity + TF)")
    ax.set_ylabel("CPU ms per frame")
    ax2.set_ylabel("raymarch samples per pixel")
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=5, fontsize=7, frameon=False)
    fig.suptitle(f"Render cost on llvmpipe — demo {res['shape'][0]}³, {res['size'][0]}×{res['size'][1]} px, "
                 f"step 1 voxel, median of {res['frames']} frame(s)")
    fig.tight_layout(rect=(0, 0.13, 1, 1))
    return F.save_png(fig, path, dpi=110)


def plot_segmentation(res: dict, path: str):
    plt = F.pyplot()
    rows = res["rows"]
    phases = list(dict.fromkeys(p for r in rows for p in r["phases"]))
    fig, ax = plt.subplots(figsize=(6, 3.4))
    x = np.array([r["voxels"] for r in rows], float) / 1e6
    bottom = np.zeros(len(rows))
    for p in phases:
        ys = np.array([r["phases"].get(p, 0.0) for r in rows])
        ax.fill_between(x, bottom, bottom + ys, step=None, alpha=0.7, label=p)
        bottom += ys
    ax.plot(x, [r["seconds"] for r in rows], "k.-", label="total (wall)")
    if res.get("real_ct"):
        c = res["real_ct"]
        ax.plot([c["voxels"] / 1e6], [c["seconds"]], "r*", ms=10, label="real CT 122×101×30")
    ax.set_xlabel("voxels (millions)")
    ax.set_ylabel("seconds")
    ax.set_title("segmentation.segment(k=6) on the demo phantom: time by phase")
    ax.legend(fontsize=6)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return F.save_png(fig, path, dpi=110)


def main(argv=None) -> int:
    args = F.parser("eval_performance_plots", __doc__).parse_args(argv)
    t0 = time.perf_counter()
    render = render_costs(args.quick)
    render["figure"] = str(plot_render(render, f"{args.out}/performance_render.png"))
    print(f"\n### render cost, demo {render['shape'][0]}³, {render['size'][0]}×{render['size'][1]} px "
          f"(CPU ms per frame, median of {render['frames']}) → {render['figure']}\n")
    print(f"baseline (intensity + TF): {render['baseline_cpu_ms']:.1f} ms, "
          f"{render['baseline_samples_per_pixel']:.1f} samples/pixel\n")
    counts = list(dict.fromkeys(r["objects"] for r in render["rows"]))
    head = ["mode", "skip"] + [f"{c} obj" for c in counts]
    table = []
    for mode in TAGGED:
        for skip in (False, True):
            rs = {r["objects"]: r for r in render["rows"] if r["mode"] == mode and r["skip"] == skip}
            table.append([mode, "on" if skip else "off"]
                         + [f"{rs[c]['cpu_ms']:.1f} ({rs[c]['samples_per_pixel']:.0f} spp)" for c in counts])
    print(F.markdown_table(head, table))
    seg = segmentation_times(args.quick)
    seg["figure"] = str(plot_segmentation(seg, f"{args.out}/performance_segmentation.png"))
    print(f"\n### segmentation time (wall s, k=6) → {seg['figure']}\n")
    phases = list(dict.fromkeys(p for r in seg["rows"] for p in r["phases"]))
    print(F.markdown_table(["grid", "voxels", "total s", "objects"] + phases,
                           [[f"{r['size']}³", r["voxels"], f"{r['seconds']:.2f}", r["objects"]]
                            + [f"{r['phases'].get(p, 0):.2f}" for p in phases] for r in seg["rows"]]))
    if seg["real_ct"]:
        print(f"\nreal CT {'×'.join(map(str, seg['real_ct']['shape']))}: {seg['real_ct']['seconds']:.2f} s")
    res = {"render": render, "segmentation": seg, "seconds": round(time.perf_counter() - t0, 1)}
    print(f"\n(total {res['seconds']} s)")
    F.write_json(args.json, res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
