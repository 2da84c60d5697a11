"""Segmentation figures (the paper's Figs. 18–22 and its phantom table).

1. ``segmentation_phantom_table.png`` — the phantom table of ``benchmarks/segment_quality.py``
   (foreground ARI and Hungarian-matched Dice per class for the pipeline, its ablations and the
   baselines) as heat maps, one per difficulty setting.  Either re-run here
   (``run_phantoms`` at ``--phantom-n``) or read from ``segment_quality.py --json FILE``
   (``--quality-json FILE``).
2. ``segmentation_2d_examples.png`` — like Figs. 18–20: image, our segmentation, multi-Otsu and
   scikit-learn KMeans (Lloyd, converged), each region painted with its mean colour, for an axial
   slice of the real CT (example scans from TotalSegmentator's test files) and two scikit-image
   sample photographs (``camera``: CC0, Lav Varshney; ``coffee``: CC0, Rachel Michetti — see
   ``skimage.data``).
3. ``segmentation_preprocessing.png`` — like Fig. 22: the camera image degraded (contrast ×0.25 and
   Gaussian noise σ = 12 grey levels), segmented with no filter at all, with the default 3³ median
   low-pass, and with global histogram equalisation or CLAHE before it; it prints each one's
   adjusted Rand index against our segmentation (default parameters) of the clean image.
4. ``segmentation_som_map.png`` — like Fig. 21: the trained 14×14 SOM codebook (the paper's map
   size; the pipeline's default is 8×8) of the coffee image (node
   colours = codebook features mapped back from [-1, 1]) with each node's hit count, and the
   camera's grey map.

    python3 -m evaluation.eval_segmentation_figures            # phantom table at n=96
    python3 -m evaluation.eval_segmentation_figures --quick    # n=24, images 64×64
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from evaluation import figures as F


# ---------------------------------------------------------------------------- helpers
def ari(a, b) -> float:
    """Adjusted Rand index of two label images (the benchmark's own implementation)."""
    from benchmarks._metrics import adjusted_rand_index

    return float(adjusted_rand_index(np.asarray(a).ravel(), np.asarray(b).ravel()))


def paint(labels, image) -> np.ndarray:
    """Each region painted with the mean colour of ``image`` inside it (uint8 RGB)."""
    from skimage.color import label2rgb

    img = np.asarray(image, np.float64)
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=-1)
    out = label2rgb(np.asarray(labels) + 1, img / 255.0, kind="avg", bg_label=-1)
    return np.clip(out * 255, 0, 255).astype(np.uint8)


def baselines(img, k: int, channel_axis=None):
    """multi-Otsu (grey only) and sklearn KMeans (Lloyd, converged) label images."""
    from skimage.filters import threshold_multiotsu
    from sklearn.cluster import KMeans

    out = {}
    x = np.asarray(img, np.float32)
    feats = x.reshape(-1, x.shape[-1]) if channel_axis is not None else x.reshape(-1, 1)
    km = KMeans(n_clusters=k, n_init=1, algorithm="lloyd", random_state=0).fit(feats)
    out["sklearn KMeans"] = km.labels_.reshape(x.shape[:2])
    grey = x.mean(-1) if channel_axis is not None else x
    out["multi-Otsu"] = np.digitize(grey, threshold_multiotsu(grey, classes=k, nbins=128))
    return out


def to_uint8(img) -> np.ndarray:
    """Window any grey image to 0..255 (1st–99th percentile) for display and for the baselines."""
    x = np.asarray(img, np.float64)
    lo, hi = np.percentile(x, (1, 99))
    return np.clip((x - lo) / max(hi - lo, 1e-9) * 255, 0, 255).astype(np.uint8)


def images(quick: bool):
    """(name, image, channel_axis, k, credit) of the 2D examples."""
    import skimage.data as data
    from skimage.transform import resize

    out = []
    if F.real_ct_available():
        from tagcast.io import load_volume

        vol = load_volume(str(F.CT_FILE))
        z = vol.data.shape[2] // 2
        # axial slice, shown radiologically: rows = anterior→posterior, columns = patient right→left
        sl = np.asarray(vol.data[:, :, z], np.float64).T[::-1, :]
        sl = np.clip(sl, -200, 300)  # soft-tissue window, as a radiologist would segment it
        credit = F.ATTRIBUTION.replace("from ", "from\n")  # two lines: fits the panel
        out.append((f"real CT, axial slice {z}", to_uint8(sl), None, 5, credit))
    out.append(("camera", data.camera(), None, 4, "skimage.data.camera (CC0, Lav Varshney)"))
    out.append(("coffee", data.coffee(), -1, 5, "skimage.data.coffee (CC0, Rachel Michetti)"))
    if quick:
        out = [(n, (resize(i, (64, 64) + i.shape[2:], preserve_range=True, anti_aliasing=True)
                    .astype(np.uint8)), ca, k, c) for n, i, ca, k, c in out]
    return out


# ---------------------------------------------------------------------------- figures
def phantom_table(quick: bool, n: int, quality_json: str | None, out_dir: str) -> dict:
    from benchmarks import segment_quality as Q

    if quality_json:
        rows = json.loads(open(quality_json).read())["phantom"]
        n = None
    else:
        settings = ["medium"] if quick else list(Q.SETTINGS)
        rows = Q.run_phantoms(n, settings, quick=True)
    plt = F.pyplot()
    settings = list(dict.fromkeys(r["setting"] for r in rows))
    classes = list(rows[0]["dice"])
    cols = ["fg ARI"] + [f"Dice {c}" for c in classes]
    fig, axes = plt.subplots(1, len(settings), figsize=(4.6 * len(settings), 0.28 * len(rows) / len(settings) + 1.6),
                             squeeze=False)
    summary = {}
    for ax, setting in zip(axes[0], settings):
        sub = [r for r in rows if r["setting"] == setting]
        m = np.array([[r["fg_ari"]] + [r["dice"][c] for c in classes] for r in sub], float)
        ax.imshow(m, cmap="viridis", vmin=0, vmax=1, aspect="auto")
        for (i, j), v in np.ndenumerate(m):
            ax.text(j, i, f"{v:.2f}", ha="center", va="center", fontsize=5.5,
                    color="white" if v < 0.6 else "black")
        ax.set_yticks(range(len(sub)), [r["method"] for r in sub], fontsize=6)
        ax.set_xticks(range(len(cols)), cols, rotation=45, ha="right", fontsize=6)
        ax.set_title(f"phantom '{setting}'" + (f", {n}³" if n else ""))
        summary[setting] = {r["method"]: {"fg_ari": r["fg_ari"], "dice": r["dice"]} for r in sub}
    fig.tight_layout()
    path = F.save_png(fig, f"{out_dir}/segmentation_phantom_table.png", dpi=110)
    print(f"\n### phantom table ({'from ' + quality_json if quality_json else f'n={n}'}) → {path}\n")
    print(F.markdown_table(["setting", "method", "fg ARI"] + [f"Dice {c}" for c in classes],
                           [[r["setting"], r["method"], f"{r['fg_ari']:.3f}"]
                            + [f"{r['dice'][c]:.3f}" for c in classes] for r in rows]))
    return {"n": n, "rows": summary, "figure": str(path)}


def examples_2d(quick: bool, out_dir: str) -> dict:
    from tagcast.segmentation import segment

    panels, out = [], {}
    for name, img, ca, k, credit in images(quick):
        t0 = time.perf_counter()
        res = segment(img, k=k, channel_axis=ca)
        dt = time.perf_counter() - t0
        base = baselines(img, k, ca)
        panels += [(img, f"{name}\n({credit})"), (paint(res.labels, img), f"tagcast segment, k={k}\n"
                                                   f"{len(res.objects)} objects, {dt:.2f} s")]
        panels += [(paint(lab, img), f"{bname}, k={k}") for bname, lab in base.items()]
        out[name] = {"k": k, "objects": len(res.objects), "seconds": dt, "shape": list(np.shape(img)),
                     "ari_vs": {b: ari(res.labels, lab) for b, lab in base.items()}}
    fig = F.image_grid(panels, ncols=4, title="2D segmentation: ours vs baselines (regions in their mean colour)",
                       panel_inches=2.3)
    path = F.save_png(fig, f"{out_dir}/segmentation_2d_examples.png", dpi=110)
    print(f"\n### 2D examples → {path}\n")
    print(F.markdown_table(["image", "k", "objects", "seconds", "ARI vs multi-Otsu", "ARI vs KMeans"],
                           [[n, d["k"], d["objects"], f"{d['seconds']:.2f}", f"{d['ari_vs']['multi-Otsu']:.3f}",
                             f"{d['ari_vs']['sklearn KMeans']:.3f}"] for n, d in out.items()]))
    return {"images": out, "figure": str(path)}


def preprocessing(quick: bool, out_dir: str) -> dict:
    import skimage.data as data
    from skimage.transform import resize

    from tagcast.segmentation import SegmentParams, segment

    clean = data.camera().astype(np.float64)
    if quick:
        clean = resize(clean, (64, 64), preserve_range=True, anti_aliasing=True)
    rng = np.random.default_rng(0)
    degraded = np.clip(clean * 0.25 + 96 + rng.normal(0, 12, clean.shape), 0, 255).astype(np.uint8)
    k = 4
    ref = segment(clean.astype(np.uint8), k=k).labels
    # the pipeline's default already low-passes (3³ median); "none" switches every filter off
    variants = {
        "none": SegmentParams(lowpass="none"),
        "median 3 (the default)": SegmentParams(),
        "global equalisation + median": SegmentParams(equalize="global"),
        "CLAHE + median": SegmentParams(equalize="adaptive"),
    }
    panels = [(clean.astype(np.uint8), "clean camera"), (degraded, "degraded: contrast ×0.25, noise σ 12"),
              (paint(ref, clean), "clean, default parameters (reference)"), (None, "")]
    out = {}
    for name, params in variants.items():
        res = segment(degraded, k=k, params=params)
        score = ari(res.labels, ref)
        out[name] = {"ari_vs_clean": score, "objects": len(res.objects)}
        panels.append((paint(res.labels, clean), f"degraded, {name}\nARI vs clean {score:.3f}"))
    fig = F.image_grid(panels, ncols=4, title="Effect of pre-processing on a degraded image (cf. paper Fig. 22)",
                       footnote="skimage.data.camera (CC0, Lav Varshney); regions painted with the clean image's "
                                "mean colour", panel_inches=2.3)
    # the empty fourth slot: histograms before / after global equalisation, as in Fig. 22 (a), (c)
    from tagcast.segmentation.preprocess import equalize

    ax = fig.axes[3]
    ax.axis("on")
    ax.hist(degraded.ravel() / 255.0, bins=64, range=(0, 1), alpha=0.6, label="degraded")
    ax.hist(equalize(degraded, method="global").ravel(), bins=64, range=(0, 1), alpha=0.6,
            label="after global equalisation")
    ax.set_yticks([])
    ax.set_xticks([])
    ax.set_title("histograms (intensity 0 → 1)", fontsize=7)
    ax.legend(fontsize=5)
    path = F.save_png(fig, f"{out_dir}/segmentation_preprocessing.png", dpi=110)
    print(f"\n### pre-processing on the degraded camera image (k={k}) → {path}\n")
    print(F.markdown_table(["variant", "objects", "ARI vs clean"],
                           [[n, d["objects"], f"{d['ari_vs_clean']:.3f}"] for n, d in out.items()]))
    return {"k": k, "variants": out, "figure": str(path)}


def som_map(quick: bool, out_dir: str) -> dict:
    import skimage.data as data
    from skimage.transform import resize

    from tagcast.segmentation import SegmentParams, segment

    plt = F.pyplot()
    params = SegmentParams(som_rows=14, som_cols=14)  # the paper's Fig. 21 map size
    coffee, camera = data.coffee(), data.camera()
    if quick:
        coffee = resize(coffee, (64, 96, 3), preserve_range=True, anti_aliasing=True).astype(np.uint8)
        camera = resize(camera, (64, 64), preserve_range=True, anti_aliasing=True).astype(np.uint8)
    fig, axes = plt.subplots(1, 3, figsize=(9.5, 3.3))
    out = {}
    for ax, (name, img, ca) in zip(axes[1:], (("coffee", coffee, -1), ("camera", camera, None))):
        res = segment(img, k=5, channel_axis=ca, params=params)
        book = np.asarray(res.som_codebook, np.float64)
        rgb = np.clip((book[..., :3] + 1) / 2, 0, 1)
        if rgb.shape[-1] == 1:
            rgb = np.repeat(rgb, 3, axis=-1)
        ax.imshow(rgb, interpolation="nearest")
        hits = np.asarray(res.som_hits)
        for (i, j), h in np.ndenumerate(hits):
            ax.text(j, i, str(int(h)), ha="center", va="center", fontsize=4,
                    color="white" if rgb[i, j].mean() < 0.5 else "black")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(f"{name}: {book.shape[0]}×{book.shape[1]} SOM, hits per node\n"
                     f"quantisation error {res.report.som_quantisation_error:.3f}, "
                     f"{res.report.som_nodes_with_hits} nodes with hits")
        out[name] = {"map": list(book.shape[:2]), "quantisation_error": res.report.som_quantisation_error,
                     "nodes_with_hits": res.report.som_nodes_with_hits,
                     "centres": np.asarray(res.centres).round(4).tolist()}
    axes[0].imshow(coffee)
    axes[0].axis("off")
    axes[0].set_title("coffee (skimage.data, CC0, Rachel Michetti)")
    fig.suptitle("Self-organising map codebooks (cf. paper Fig. 21): node colour = codebook vector")
    fig.tight_layout()
    path = F.save_png(fig, f"{out_dir}/segmentation_som_map.png", dpi=110)
    print(f"\n### SOM maps → {path}\n")
    print(F.markdown_table(["image", "map", "quantisation error", "nodes with hits"],
                           [[n, "×".join(map(str, d["map"])), f"{d['quantisation_error']:.4f}", d["nodes_with_hits"]]
                            for n, d in out.items()]))
    return {"maps": out, "figure": str(path)}


def main(argv=None) -> int:
    ap = F.parser("eval_segmentation_figures", __doc__)
    ap.add_argument("--phantom-n", type=int, default=96, help="phantom size for the table (default 96, as segment_quality.py)")
    ap.add_argument("--quality-json", metavar="FILE", help="read the phantom table from segment_quality.py --json")
    args = ap.parse_args(argv)
    return F.timed_main(args, lambda: {
        "phantom_table": phantom_table(args.quick, 24 if args.quick else args.phantom_n,
                                       args.quality_json, args.out),
        "examples_2d": examples_2d(args.quick, args.out),
        "preprocessing": preprocessing(args.quick, args.out),
        "som_map": som_map(args.quick, args.out)})


if __name__ == "__main__":
    sys.exit(main())
