"""Accuracy of the segmentation pipeline against known labels and standard baselines.

Synthetic phantoms (``benchmarks/phantoms.py``; three difficulty settings) with six classes —
air, soft tissue, two organs of overlapping intensity, bone, small bright lesions — under a
bias field, noise and partial volume.  For each setting it prints Dice per class
(Hungarian-matched: clusters ↔ classes by ``scipy.optimize.linear_sum_assignment`` on the Dice
matrix) and the foreground adjusted Rand index (voxels whose true class is not air) for

* the default pipeline, and the pipeline with each phase switched off in turn;
* Fisher variants (both variance readings, all voxels / ambiguous voxels only);
* scikit-learn ``KMeans`` (Lloyd, converged) and multi-Otsu on the intensities, each alone and
  followed by the same majority vote (2 passes, 26 neighbours).

Object IDs are mapped back to their intensity cluster (``ObjectInfo.cluster``) so the epsilon
split does not count as an error against class labels.  The full variant table runs on the
``--seeds`` phantoms; the ``--check-seeds`` phantoms run only the default against the four
baselines (a robustness check over more geometry, bias and noise draws).  Then the real CT
(``../shared/data/totalseg/example_ct_sm.nii.gz`` + ``example_seg.nii.gz``) and MR
(``example_mr_sm.nii.gz`` + ``example_seg_mr.nii.gz``): per organ group, the cluster holding
most of its voxels, that cluster's Dice with the organ and the purity.

    python3 -m benchmarks.segment_quality            # n=96: every variant on seeds 1-3, then
                                                     # default vs baselines on seeds 4-16
    python3 -m benchmarks.segment_quality --seeds 4,5 --check-seeds none --no-ct
    python3 -m benchmarks.segment_quality --quick    # tiny smoke run
    python3 -m benchmarks.segment_quality --json out.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from benchmarks._metrics import adjusted_rand_index, contingency, matched_dice  # noqa: E402
from benchmarks.nuclei_phantom import nuclei_phantom  # noqa: E402
from benchmarks.phantoms import CLASS_NAMES, SETTINGS, make_phantom  # noqa: E402
from tagcast.segmentation import SegmentParams, segment  # noqa: E402
from tagcast.segmentation.recombine import majority_vote  # noqa: E402

TOTALSEG = REPO.parent / "shared" / "data" / "totalseg"
# TotalSegmentator "total" class IDs (v2) grouped into the tissues a CT clustering can separate
ORGANS = {
    "bone": list(range(25, 51)) + list(range(69, 79)) + list(range(91, 117)),
    "lung": [10, 11, 12, 13, 14],
    "liver": [5],
    "kidneys": [2, 3],
    "spleen": [1],
    "fat+muscle (unlabelled body)": None,  # not in the label file; left out
}
# TotalSegmentator "total_mr" class IDs (v2) for the same groups (19 = vertebrae)
MR_ORGANS = {"liver": [5], "spleen": [1], "kidneys": [2, 3], "vertebrae": [19]}


# ---------------------------------------------------------------------------- metrics

def score(truth, pred, n_classes):
    fg = truth > 0
    return matched_dice(truth, pred, n_classes), adjusted_rand_index(truth[fg], pred[fg])


# ---------------------------------------------------------------------------- methods

def cluster_labels(res) -> np.ndarray:
    """Object IDs → their intensity cluster (ID 0 = the background cluster 0), undoing the split."""
    lut = np.zeros(int(res.labels.max()) + 1, np.int64)
    for o in res.objects:
        lut[o.id] = o.cluster
    return lut[res.labels]


#: what the check seeds run besides the baselines: the default and the two choices that were
#: made for robustness across draws (shading correction, Davies–Bouldin centre choice)
CHECK_VARIANTS = ("default", "no bias-field correction", "even centres (no Davies–Bouldin choice)")


def variants(quick: bool, k: int):
    """The default and the default with one phase or option changed."""
    base = SegmentParams()
    v = {
        "default": base,
        "no SOM training (Fig. 8 init only)": base.replace(
            som_rows=1, som_cols=k, som_steps=1, som_refine_steps=0, background_first=False),
        "no background-first": base.replace(background_first=False),
        "no k-means rounds": base.replace(kmeans_rounds=0),
        "no Fisher": base.replace(fisher="off"),
        "Fisher Σv (sum reading)": base.replace(fisher="sum"),
        "Fisher ambiguous only": base.replace(fisher_scope="ambiguous"),
        "Fisher to any cluster (eq. 4 alone)": base.replace(fisher_targets="all"),
        "+edges": base.replace(edges=True),
        "no vote": base.replace(vote_iterations=0),
        "+busyness 0.25": base.replace(busyness_weight=0.25),
        "no low-pass": base.replace(lowpass="none"),
        "no bias-field correction": base.replace(bias_degree=0),
        "bias field from cluster ratios": base.replace(bias_method="clusters"),
        "even centres (no Davies–Bouldin choice)": base.replace(centres="even"),
        "no bright-tail centre": base.replace(bright_tail=False),
        "tail: no vote protection": base.replace(tail_protect=0),
        "tail replaces the least useful centre": base.replace(tail_swap="least_useful"),
        "Gaussian low-pass σ 0.7 (old default)": base.replace(lowpass="gaussian"),
    }
    if not quick:
        v.update({
            "bias degree 2": base.replace(bias_degree=2),
            "bias degree 2, cluster ratios": base.replace(bias_degree=2, bias_method="clusters"),
            "Fisher 3 sweeps": base.replace(fisher_sweeps=3),
            "Fisher guard 0.1": base.replace(fisher_min_fraction=0.1),
            "Fisher guard 0.9": base.replace(fisher_min_fraction=0.9),
            "old default (Gaussian σ 0.7, even centres, no tail, 3 rounds, 1 sweep, guard 0.9)":
                base.replace(lowpass="gaussian", centres="even", bright_tail=False,
                             kmeans_rounds=3, fisher_sweeps=1, fisher_min_fraction=0.9),
            "Fisher 1 sweep": base.replace(fisher_sweeps=1),
            "k-means 3 rounds": base.replace(kmeans_rounds=3),
            "weighted k-means centres": base.replace(centres="weighted_kmeans"),
            "ward centres": base.replace(centres="ward"),
            "k-means 10 rounds": base.replace(kmeans_rounds=10),
            "+edges thr 2": base.replace(edges=True, edge_threshold=2.0),
            "vote 1 pass": base.replace(vote_iterations=1),
            "vote 4 passes": base.replace(vote_iterations=4),
            "vote gate 3": base.replace(vote_gate=3.0),
            "Gaussian low-pass σ 0.6": base.replace(lowpass="gaussian", lowpass_sigma=0.6),
            "Gaussian low-pass σ 1.0": base.replace(lowpass="gaussian", lowpass_sigma=1.0),
            "pipeline seed 1": base.replace(seed=1),
            "pipeline seed 2": base.replace(seed=2),
            "+equalize global": base.replace(equalize="global"),
        })
    return v


def baselines(img, k):
    from skimage.filters import threshold_multiotsu
    from sklearn.cluster import KMeans

    out = {}
    x = img.reshape(-1, 1).astype(np.float32)
    km = KMeans(n_clusters=k, n_init=1, algorithm="lloyd", random_state=0).fit(x)
    out["sklearn KMeans"] = km.labels_.reshape(img.shape).astype(np.uint8)
    thr = threshold_multiotsu(img, classes=k, nbins=128)
    out["multi-Otsu"] = np.digitize(img, thr).astype(np.uint8)
    for name in list(out):
        out[name + " + vote"] = majority_vote(out[name], iterations=2)
    return out


# ---------------------------------------------------------------------------- runs

def run_phantoms(n: int, settings, quick: bool, seed: int = 1, default_only: bool = False):
    """Rows of scores per setting: every variant (or only the default) and the baselines."""
    k = len(CLASS_NAMES)
    rows = []
    todo = variants(quick, k)
    if default_only:
        todo = {name: todo[name] for name in CHECK_VARIANTS}
    for setting in settings:
        img, truth = make_phantom(n, setting=setting, seed=seed)
        results = {}
        lesion_lost = {}
        for name, params in todo.items():
            t0 = time.perf_counter()
            res = segment(img, k=k, params=params)
            dt = time.perf_counter() - t0
            results[name] = (cluster_labels(res), dt, res.report)
            lesion_lost[name] = int(np.count_nonzero((truth == 5) & (res.labels == 0)))
        for name, lab in baselines(img, k).items():
            results[name] = (lab, float("nan"), None)
        for name, (lab, dt, rep) in results.items():
            dice, ari = score(truth, lab, k)
            extra = {}
            if rep is not None and rep.j_before is not None:
                extra = {"j_before": rep.j_before, "j_after": rep.j_after,
                         "moves": rep.fisher_moves}
            if name in lesion_lost:
                extra["lesion_in_background"] = lesion_lost[name]
            rows.append({"seed": seed, "setting": setting, "method": name, "fg_ari": ari,
                         "dice": dict(zip([CLASS_NAMES[i] for i in range(k)], dice.round(4))),
                         "seconds": dt, **extra})
    return rows


def _is_baseline(name: str) -> bool:
    return name.startswith(("sklearn", "multi"))


def best_baselines(rows) -> dict:
    """{(seed, setting): the row of the best of the four baselines (highest fg ARI)}."""
    best = {}
    for r in rows:
        key = (r["seed"], r["setting"])
        if _is_baseline(r["method"]) and (key not in best or r["fg_ari"] > best[key]["fg_ari"]):
            best[key] = r
    return best


def wins(rows, method: str = "default") -> tuple[int, int]:
    """(runs where ``method`` beats the best baseline, runs of ``method``)."""
    best = best_baselines(rows)
    mine = [r for r in rows if r["method"] == method]
    return sum(r["fg_ari"] > best[(r["seed"], r["setting"])]["fg_ari"] for r in mine), len(mine)


def print_phantom_table(rows, n):
    """Full table per setting for one seed's rows; returns {setting: (default, best baseline)}."""
    names = list(CLASS_NAMES.values())
    out = {}
    for setting in dict.fromkeys(r["setting"] for r in rows):
        cfg = SETTINGS[setting]
        print(f"\n### phantom {n}³, seed {rows[0]['seed']}, setting '{setting}' (noise "
              f"{cfg['noise']}, bias ±{cfg['bias']:.0%}, texture {cfg['texture']})\n")
        print("| method | fg ARI | " + " | ".join(f"Dice {c}" for c in names) + " | notes |")
        print("|---|---|" + "---|" * len(names) + "---|")
        sub = [r for r in rows if r["setting"] == setting]
        best = best_baselines(sub)[(sub[0]["seed"], setting)]
        for r in sub:
            note = ""
            if "j_before" in r:
                note = f"J {r['j_before']:.3g}→{r['j_after']:.3g}, {r['moves']} moves"
            if r.get("lesion_in_background"):
                note += f"; {r['lesion_in_background']} lesion voxels → ID 0"
            print(f"| {r['method']} | {r['fg_ari']:.3f} | "
                  + " | ".join(f"{r['dice'][c]:.3f}" for c in names) + f" | {note} |")
        d = next(r for r in sub if r["method"] == "default")
        verdict = "beats" if d["fg_ari"] > best["fg_ari"] else "DOES NOT beat"
        print(f"\ndefault fg ARI {d['fg_ari']:.3f} {verdict} the best baseline "
              f"({best['method']}) {best['fg_ari']:.3f}: margin {d['fg_ari'] - best['fg_ari']:+.3f}")
        out[setting] = (d, best)
    return out


def print_summary(rows):
    """Default vs the best baseline per seed and setting, the worst margin, and per variant the
    mean / worst foreground ARI and mean lesion Dice over every seed and setting."""
    print("\n### summary over seeds and settings\n")
    print("| seed | setting | default fg ARI | best baseline | its fg ARI | margin | "
          "default Dice lesion |")
    print("|---|---|---|---|---|---|---|")
    best = best_baselines(rows)
    margins = []
    for d in (r for r in rows if r["method"] == "default"):
        b = best[(d["seed"], d["setting"])]
        m = d["fg_ari"] - b["fg_ari"]
        margins.append(m)
        print(f"| {d['seed']} | {d['setting']} | {d['fg_ari']:.3f} | {b['method']} | "
              f"{b['fg_ari']:.3f} | {m:+.3f} | {d['dice']['lesion']:.3f} |")
    worst = min(margins)
    print(f"\nworst-case margin of the default over the best baseline: {worst:+.3f} "
          f"(won {sum(m > 0 for m in margins)} of {len(margins)})")
    print("\n| method | mean fg ARI | worst fg ARI | mean Dice lesion | worst Dice lesion | "
          "beats the best baseline | runs |")
    print("|---|---|---|---|---|---|---|")
    for name in dict.fromkeys(r["method"] for r in rows):
        sub = [r for r in rows if r["method"] == name]
        a = [r["fg_ari"] for r in sub]
        les = [r["dice"]["lesion"] for r in sub]
        won = "" if _is_baseline(name) else "{} of {}".format(*wins(rows, name))
        print(f"| {name} | {np.mean(a):.3f} | {min(a):.3f} | {np.mean(les):.3f} | {min(les):.3f} "
              f"| {won} | {len(sub)} |")
    return worst


def organ_agreement(image_path, labels_path, organs, k: int, title: str):
    """Per organ group: the cluster holding most of its voxels, its purity and Dice."""
    import nibabel as nib

    if not image_path.exists():
        print(f"\n({title} skipped: {image_path} not found)")
        return None
    img = np.asarray(nib.load(image_path).dataobj).astype(np.float32)
    seg = np.asarray(nib.load(labels_path).dataobj).astype(np.int64)
    res = segment(img, k=k, spacing=(3.0, 3.0, 3.0))
    clus = cluster_labels(res)  # 0 = background cluster, 1.. = clusters by brightness
    n_cl = int(clus.max()) + 1
    out = []
    print(f"\n### {title} ({'×'.join(map(str, img.shape))}, 3 mm), k={k}: organ ↔ cluster "
          "agreement\n")
    means = [float(img[clus == c].mean()) if np.any(clus == c) else float("nan")
             for c in range(n_cl)]
    print("clusters (mean intensity): " + ", ".join(f"{c}: {m:.0f}" for c, m in enumerate(means)))
    field = res.report.bias_field_range
    print("bias field: " + ("off" if field is None else f"{field[0]:.3f}–{field[1]:.3f}"))
    print("\n| organ | voxels | best cluster (mean) | purity | Dice |")
    print("|---|---|---|---|---|")
    for organ, ids in organs.items():
        if ids is None:
            continue
        m = np.isin(seg, ids)
        if not m.any():
            continue
        counts = np.bincount(clus[m], minlength=n_cl)
        best = int(np.argmax(counts))
        purity = counts[best] / m.sum()
        in_best = clus == best
        dice = 2 * np.count_nonzero(in_best & m) / (np.count_nonzero(in_best) + m.sum())
        out.append({"organ": organ, "voxels": int(m.sum()), "cluster": best,
                    "cluster_mean": means[best], "purity": float(purity), "dice": float(dice)})
        print(f"| {organ} | {int(m.sum())} | {best} ({means[best]:.0f}) | {purity:.3f} | {dice:.3f} |")
    print(f"\n{len(res.objects)} objects after the epsilon split; pipeline {res.report.total_seconds:.2f} s")
    return out


def run_ct(k: int = 5):
    """The real CT (TotalSegmentator's test crop, HU) against its organ labels at ``k``."""
    return organ_agreement(TOTALSEG / "example_ct_sm.nii.gz", TOTALSEG / "example_seg.nii.gz",
                           ORGANS, k, "real CT example_ct_sm")


def run_mr(k: int = 5):
    """The real MR (TotalSegmentator's test crop) against its organ labels."""
    return organ_agreement(TOTALSEG / "example_mr_sm.nii.gz", TOTALSEG / "example_seg_mr.nii.gz",
                           MR_ORGANS, k, "real MR example_mr_sm")


def run_2d(n: int = 256, seeds=range(1, 7)):
    """2D phantoms (a slice-like scene: the classes fill more of the image than in 3D, the
    lesions are ~1.4 % of the pixels): the default against the best of the four baselines."""
    k = len(CLASS_NAMES)
    print(f"\n### 2D phantoms {n}², seeds {seeds[0]}-{seeds[-1]}: default vs the best baseline\n")
    print("| setting | seed | default fg ARI | rule kept | even centres | no bias correction | "
          "best baseline | its fg ARI | margin |")
    print("|---|---|---|---|---|---|---|---|---|")
    out = []
    others = {"even": SegmentParams(centres="even"), "no_bias": SegmentParams(bias_degree=0)}
    for setting in SETTINGS:
        for seed in seeds:
            img, truth = make_phantom(n, setting=setting, ndim=2, seed=seed)
            res = segment(img, k=k)
            ari = score(truth, cluster_labels(res), k)[1]
            alt = {nm: score(truth, cluster_labels(segment(img, k=k, params=p)), k)[1]
                   for nm, p in others.items()}
            name, best = max(((nm, score(truth, lab, k)[1]) for nm, lab in baselines(img, k).items()),
                             key=lambda t: t[1])
            out.append({"setting": setting, "seed": seed, "fg_ari": ari, "best_baseline": name,
                        "baseline_fg_ari": best, "centre_rule": res.report.centre_rule,
                        **{f"fg_ari_{nm}": v for nm, v in alt.items()}})
            print(f"| {setting} | {seed} | {ari:.3f} | {res.report.centre_rule} | {alt['even']:.3f} "
                  f"| {alt['no_bias']:.3f} | {name} | {best:.3f} | {ari - best:+.3f} |")
    for key, label in (("fg_ari", "default"), ("fg_ari_even", "even centres"),
                       ("fg_ari_no_bias", "no bias correction")):
        margins = [r[key] - r["baseline_fg_ari"] for r in out]
        print(f"\n2D, {label}: won {sum(m > 0 for m in margins)} of {len(margins)}, worst margin "
              f"{min(margins):+.3f}, mean fg ARI {np.mean([r[key] for r in out]):.3f}")
    return out


# ---------------------------------------------------------------------------- real-scan table

def best_object_dice(truth, pred) -> dict:
    """{object of ``truth``: the Dice of the best object of ``pred`` (ID 0 of ``pred`` is not
    an object)}."""
    t = np.asarray(truth, np.int64).ravel()
    p = np.asarray(pred, np.int64).ravel()
    c = contingency(t, p).astype(np.float64)
    tsz, psz = c.sum(1), c.sum(0)
    out = {}
    for obj in np.flatnonzero(tsz[1:]) + 1:
        d = 2 * c[obj] / (tsz[obj] + psz)
        d[0] = 0.0
        out[int(obj)] = float(d.max())
    return out


def majority_tissue_dice(truth, pred) -> dict:
    """{tissue ≥ 1: Dice} with each predicted label (ID 0 included) given to the tissue it
    overlaps most — the issue's "each output object matched to the tissue it overlaps most"."""
    t = np.asarray(truth, np.int64).ravel()
    c = contingency(t, np.asarray(pred, np.int64).ravel())
    tissue_of = np.argmax(c, axis=0)
    out = {}
    for tis in range(1, c.shape[0]):
        mine = tissue_of == tis
        inter = float(c[tis, mine].sum())
        size_p = float(c[:, mine].sum())
        size_t = float(c[tis].sum())
        if size_t:
            out[tis] = 2 * inter / (size_t + size_p) if size_t + size_p else 0.0
    return out


def kmeans_mv3(img, k):
    """The issue's baseline: scikit-learn KMeans(k) (Lloyd, n_init 1) on the raw intensities,
    then 3 passes of the 26-neighbour majority vote; clusters in brightness order."""
    from sklearn.cluster import KMeans

    km = KMeans(n_clusters=k, n_init=1, algorithm="lloyd", random_state=0).fit(
        img.reshape(-1, 1).astype(np.float32))
    order = np.argsort(np.argsort(km.cluster_centers_[:, 0]))
    lab = order[km.labels_].reshape(img.shape).astype(np.uint8)
    return majority_vote(lab, iterations=3)


def components(clusters):
    """Objects of a cluster map: the 26-connected parts of every cluster but the darkest (0)."""
    from scipy import ndimage as ndi

    out = np.zeros(clusters.shape, np.int64)
    nxt = 0
    full = ndi.generate_binary_structure(clusters.ndim, clusters.ndim)
    for c in range(1, int(clusters.max()) + 1):
        comp, n = ndi.label(clusters == c, full)
        out[comp > 0] = comp[comp > 0] + nxt
        nxt += n
    return out


class Case:
    """One row of the real-scan table: image, truth, spacing, k and how it is scored
    (``"objects"``: best automatic object per truth object; ``"tissues"``: majority-matched
    tissue Dice)."""

    def __init__(self, name, image, truth, spacing, k, metric, real=True):
        self.name, self.image, self.truth, self.spacing = name, image, truth, tuple(spacing)
        self.k, self.metric, self.real = k, metric, real

    def score(self, labels) -> tuple[float, dict]:
        per = (best_object_dice if self.metric == "objects" else majority_tissue_dice)(
            self.truth, labels)
        return float(np.mean(list(per.values()))), per

    def baseline(self):
        """KMeans+MV3 scored the same way (its objects: the clusters' connected parts)."""
        lab = kmeans_mv3(self.image, self.k)
        return self.score(components(lab) if self.metric == "objects" else lab)


def _real(report):
    from benchmarks import real_scans

    return real_scans.load(report=report)


def table_cases(which: str, quick: bool = False, report=print) -> list:
    """The tuning (``"tune"``) or held-out (``"held"``) cases; real scans first, then the
    phantoms of the two generators.  Cases whose data is missing are reported and left out."""
    from benchmarks.segment_cases import blob_phantom, degrade

    scans = _real(report)
    out = []

    def add(scan, name, k, metric, degr=None, zoom=1):
        if scan not in scans:
            return
        c = scans[scan]
        img, truth, spacing = c.image, c.truth, c.spacing
        if zoom != 1:  # finer voxels: linear for the image, nearest for the labels
            from scipy import ndimage as ndi

            img = ndi.zoom(np.asarray(img, np.float32), zoom, order=1)
            truth = ndi.zoom(truth, zoom, order=0)
            spacing = tuple(s / zoom for s in spacing)
        img = img if degr is None else degrade(img, **degr)
        out.append(Case(name, img, truth, spacing, k, metric))

    if which == "tune":
        add("shared CT organs", "shared CT organs", 5, "objects")
        add("shared CT organs", "shared CT + noise 20 HU", 5, "objects",
            dict(kind="ct", noise=20, seed=1))
        add("shared MR organs", "shared MR organs", 5, "objects")
        add("shared MR organs", "shared MR, random bias ±20 %, noise 15", 5, "objects",
            dict(kind="mr", bias="random", strength=0.2, noise=15, seed=2))
        add("shared MR organs", "shared MR, coil bias ±30 %, noise 5", 5, "objects",
            dict(kind="mr", bias="coil", strength=0.3, noise=5, seed=3))
        # the same organs at 1.5 mm voxels (×2, then noise at that scale): parts of one
        # cluster can be 3 mm apart here, below epsilon (at 3 mm they are ≥ 6 mm apart)
        add("shared CT organs", "shared CT at 1.5 mm (×2) + noise 20 HU", 5, "objects",
            dict(kind="ct", noise=20, seed=9), zoom=2)
        add("shared MR organs", "shared MR at 1.5 mm (×2), random bias ±20 %, noise 15", 5,
            "objects", dict(kind="mr", bias="random", strength=0.2, noise=15, seed=10), zoom=2)
        phantom_seeds, blob_seeds = [(1, "medium"), (2, "hard")], [1, 2]
        nuclei_seeds = [(1, 1.0), (2, 0.5)]
    else:
        add("lung CT lesion", "lung CT tumour", 5, "objects")
        add("lung CT lesion", "lung CT tumour + noise 30 HU", 5, "objects",
            dict(kind="ct", noise=30, seed=4))
        add("brain MR lesion", "brain MR lesion", 5, "objects")
        add("brain MR lesion", "brain MR lesion, poly bias ±20 %, noise 10", 5, "objects",
            dict(kind="mr", bias="poly", strength=0.2, noise=10, seed=5))
        add("3D nuclei", "3D nuclei (instances)", 3, "objects")
        add("MNI T1 grey/white", "MNI T1 grey/white", 5, "tissues")
        add("MNI T1 grey/white", "MNI T1, random bias ±20 %, noise 15 (issue 21)", 5, "tissues",
            dict(kind="mr", bias="random", strength=0.2, noise=15, seed=6))
        add("MNI T1 grey/white", "MNI T1, poly bias ±20 %, noise 5", 5, "tissues",
            dict(kind="mr", bias="poly", strength=0.2, noise=5, seed=7))
        add("MNI T1 grey/white", "MNI T1, coil bias ±30 %, noise 10", 5, "tissues",
            dict(kind="mr", bias="coil", strength=0.3, noise=10, seed=8))
        phantom_seeds, blob_seeds = [(3, "medium"), (4, "hard")], [3, 4]
        nuclei_seeds = [(3, 1.0)]
    n = 24 if quick else 64
    for seed, setting in phantom_seeds[:1] if quick else phantom_seeds:
        img, truth = make_phantom(n, setting=setting, seed=seed)
        out.append(Case(f"phantom (body) seed {seed} {setting}", img, truth, (1, 1, 1),
                        len(CLASS_NAMES), "tissues", real=False))
    for seed in blob_seeds[:1] if quick else blob_seeds:
        img, truth = blob_phantom(n, seed=seed)
        out.append(Case(f"phantom (blobs) seed {seed}", img, truth + 1, (1, 1, 1), 5,
                        "tissues", real=False))
    for seed, mm in [] if quick else nuclei_seeds:
        img, truth = nuclei_phantom(seed=seed)
        out.append(Case(f"phantom (nuclei) seed {seed}, {mm:g} mm voxels", img, truth,
                        (mm,) * 3, 3, "objects", real=False))
    if quick:
        out = [c for c in out if not c.real][:1] + [c for c in out if c.real][:1]
    return out


def table_variants(quick: bool = False) -> dict:
    """The default, the paper's phases without the modality defaults, and one change each."""
    base = SegmentParams()
    v = {"default": base,
         "paper phases only (modality generic)": base.replace(modality="generic"),
         "MRF (β 0.6) instead of the vote": base.replace(spatial_prior="mrf"),
         "vote instead of MRF": base.replace(spatial_prior="vote"),
         "no neck split": base.replace(necks=False),
         "neck split on": base.replace(necks=True),
         "no Fisher": base.replace(fisher="off"),
         "no bias-field correction": base.replace(bias_degree=0),
         SPLIT_BOXES: SplitRule(distance="boxes"),
         }
    if quick:
        return v
    v.update({
        "MRF β 0.3": base.replace(spatial_prior="mrf", mrf_beta=0.3),
        "MRF β 1.0": base.replace(spatial_prior="mrf", mrf_beta=1.0),
        "MRF β 1.5": base.replace(spatial_prior="mrf", mrf_beta=1.5),
        "neck depth 2 mm": base.replace(neck_depth_mm=2.0),
        "neck depth 5 mm": base.replace(neck_depth_mm=5.0),
        "inner background on": base.replace(inner_background=True),
        "no inner background": base.replace(inner_background=False),
        "SOM centres (no HU table)": base.replace(centre_init="som"),
        "bias degree 2": base.replace(bias_degree=2),
        "bias from cluster ratios": base.replace(bias_method="clusters"),
        "no low-pass": base.replace(lowpass="none"),
        "no bright-tail centre": base.replace(bright_tail=False),
        "vote 3 passes": base.replace(vote_iterations=3),
        "no vote": base.replace(vote_iterations=0, spatial_prior="vote"),
        "no epsilon split": base.replace(epsilon_mm=None),
        "even centres": base.replace(centres="even"),
        "k-means 0 rounds": base.replace(kmeans_rounds=0),
        "no SOM training (Fig. 8 init only)": base.replace(
            som_rows=1, som_cols=5, som_steps=1, som_refine_steps=0, background_first=False),
        "no background-first": base.replace(background_first=False),
        "+edges": base.replace(edges=True),
        "epsilon 3 mm": base.replace(epsilon_mm=3.0),
        "epsilon 8 mm": base.replace(epsilon_mm=8.0),
        "epsilon 12 mm": base.replace(epsilon_mm=12.0),
        "epsilon 5 mm without the radius bound (before)": base.replace(
            split_radius_fraction=None),
    })
    return v


class SplitRule:
    """A variant of the default that differs only in the epsilon split's arguments (which are
    not SegmentParams fields, e.g. ``distance="boxes"``, the bounding-box rule before issue
    21's second round): the pipeline runs without its split, then the epsilon split and the
    neck split run here exactly as phase 1.6's end does."""

    def __init__(self, params=None, **split_kwargs):
        self.params = SegmentParams() if params is None else params
        self.split_kwargs = split_kwargs

    def run(self, case):
        """``(labels, number of objects, modality)`` for one case."""
        from tagcast.segmentation.modality import resolve_params
        from tagcast.segmentation.necks import split_necks
        from tagcast.segmentation.split import epsilon_split

        p = self.params
        res = segment(case.image, k=case.k, params=p.replace(epsilon_mm=None, necks=False),
                      spacing=case.spacing)
        full = resolve_params(p, res.report.modality)
        lab = res.labels
        if full.epsilon_mm is not None:
            kw = {"radius_fraction": full.split_radius_fraction, **self.split_kwargs}
            lab = epsilon_split(lab, epsilon_mm=full.epsilon_mm, spacing=case.spacing,
                                min_fraction=full.split_min_fraction,
                                min_voxels=full.split_min_voxels, **kw)[0]
        if full.necks:
            lab = split_necks(lab, spacing=case.spacing, depth_mm=full.neck_depth_mm,
                              min_voxels=full.split_min_voxels)[0]
        return lab, len(np.unique(lab)) - (1 if (lab == 0).any() else 0), res.report.modality


def run_table(cases, variants) -> list:
    """Rows ``{case, method, score, per, seconds, objects, modality}`` for every case × method,
    and the KMeans+MV3 baseline.  A variant is a :class:`SegmentParams` or a
    :class:`SplitRule`."""
    rows = []
    for case in cases:
        base, per = case.baseline()
        rows.append({"case": case.name, "real": case.real, "method": BASELINE, "score": base,
                     "per": per, "metric": case.metric})
        for name, params in variants.items():
            t0 = time.process_time()
            if isinstance(params, SplitRule):
                labels, n_objects, modality = params.run(case)
            else:
                res = segment(case.image, k=case.k, params=params, spacing=case.spacing)
                labels, n_objects, modality = res.labels, len(res.objects), res.report.modality
            sc, per = case.score(labels)
            rows.append({"case": case.name, "real": case.real, "method": name, "score": sc,
                         "per": per, "cpu_s": time.process_time() - t0, "metric": case.metric,
                         "objects": n_objects, "modality": modality})
        print(f"  ({case.name}: done)", file=sys.stderr, flush=True)
    return rows


BASELINE = "KMeans+MV3"
#: the epsilon split's earlier rule, kept in the table to show the change (docs/segmentation.md)
SPLIT_BOXES = "epsilon split by bounding-box gap (before)"


def _get(rows, case, method):
    return next(r for r in rows if r["case"] == case and r["method"] == method)


def print_case_table(rows, title, columns=("default", "paper phases only (modality generic)",
                                           "MRF (β 0.6) instead of the vote")):
    """Per case: the default and a few variants against the baseline."""
    cases = list(dict.fromkeys(r["case"] for r in rows))
    cols = [c for c in columns if any(r["method"] == c for r in rows)]
    print(f"\n### {title}\n")
    print("| case | metric | modality | objects | " + " | ".join(cols) + f" | {BASELINE} | "
          "default − baseline |")
    print("|---|---|---|---|" + "---|" * len(cols) + "---|---|")
    margins = []
    for c in cases:
        d = _get(rows, c, "default")
        b = _get(rows, c, BASELINE)["score"]
        margins.append((d["score"] - b, d["real"]))
        metric = "best object" if d["metric"] == "objects" else "tissue"
        print(f"| {c} | {metric} | {d['modality']} | {d['objects']} | "
              + " | ".join(f"{_get(rows, c, m)['score']:.3f}" for m in cols)
              + f" | {b:.3f} | {d['score'] - b:+.3f} |")
    real = [m for m, r in margins if r]
    allm = [m for m, _ in margins]
    print(f"\ndefault − {BASELINE}: mean {np.mean(allm):+.3f}, worst {min(allm):+.3f}, "
          f"won {sum(m > 0 for m in allm)} of {len(allm)}"
          + (f"; real cases: mean {np.mean(real):+.3f}, worst {min(real):+.3f}, won "
             f"{sum(m > 0 for m in real)} of {len(real)}" if real else ""))
    return allm


def print_variant_table(rows, title):
    """Per method: mean and worst score and margin over the baseline across the cases."""
    cases = list(dict.fromkeys(r["case"] for r in rows))
    base = {c: _get(rows, c, BASELINE)["score"] for c in cases}
    print(f"\n### {title}\n")
    print("| method | mean score | worst score | mean − baseline | worst − baseline | real: "
          "mean | real: worst − baseline | CPU s (sum) |")
    print("|---|---|---|---|---|---|---|---|")
    for m in dict.fromkeys(r["method"] for r in rows):
        sub = [r for r in rows if r["method"] == m]
        sc = [r["score"] for r in sub]
        mg = [r["score"] - base[r["case"]] for r in sub]
        rs = [r["score"] for r in sub if r["real"]]
        rm = [r["score"] - base[r["case"]] for r in sub if r["real"]]
        cpu = sum(r.get("cpu_s", 0.0) for r in sub)
        print(f"| {m} | {np.mean(sc):.3f} | {min(sc):.3f} | {np.mean(mg):+.3f} | {min(mg):+.3f} "
              f"| {np.mean(rs) if rs else float('nan'):.3f} | "
              f"{min(rm) if rm else float('nan'):+.3f} | {cpu:.1f} |")


def print_organs(rows, case, names=None):
    """Per organ of one case: the default's best object Dice and the baseline's."""
    d, b = _get(rows, case, "default"), _get(rows, case, BASELINE)
    print(f"\n#### {case}: best automatic object per organ (Dice)\n")
    print("| organ ID | default | " + BASELINE + " |")
    print("|---|---|---|")
    for obj in d["per"]:
        print(f"| {obj} | {d['per'][obj]:.3f} | {b['per'].get(obj, 0.0):.3f} |")
    v = list(d["per"].values())
    print(f"\nmean {np.mean(v):.3f}, organs > 0.7: {sum(x > 0.7 for x in v)} of {len(v)} "
          f"(baseline mean {np.mean(list(b['per'].values())):.3f}, > 0.7: "
          f"{sum(x > 0.7 for x in b['per'].values())})")


def pick_cases(cases, names):
    """The cases whose name contains one of ``names`` (case-insensitive); all when None."""
    if not names:
        return cases
    return [c for c in cases if any(n.lower() in c.name.lower() for n in names)]


def run_split_rules(names=None, held_only: bool = False, tuning_only: bool = False):
    """The epsilon split's rules (:mod:`benchmarks.split_rules`) on the tuning cases, then on
    the held-out cases, as separate tables."""
    from benchmarks.split_rules import print_rule_table, run_rules

    out = {}
    for which, title in (("tune", "Split rules, tuning cases (the rule is chosen on these)"),
                         ("held", "Split rules, held-out cases (not used for the choice)")):
        if (which == "tune" and held_only) or (which == "held" and tuning_only):
            continue
        rows = run_rules(pick_cases(table_cases(which), names))
        if rows:
            print_rule_table(rows, title)
        out[which] = rows
    return out


def run_real_table(quick: bool = False, held_only: bool = False, names=None):
    """The main table: tuning cases with every variant, then the held-out cases."""
    out = {}
    variants = table_variants(quick)
    if not held_only:
        tune = pick_cases(table_cases("tune", quick), names)
        print("\n## Real-scan table, tuning cases (defaults chosen on these)")
        rows = run_table(tune, variants)
        print_case_table(rows, "tuning cases: default vs KMeans+MV3 (same run)",
                         columns=("default", "paper phases only (modality generic)",
                                  "MRF (β 0.6) instead of the vote", SPLIT_BOXES))
        print_variant_table(rows, "tuning cases: every variant, mean and worst")
        for case in ("shared CT organs", "shared MR organs"):
            if any(r["case"] == case for r in rows):
                print_organs(rows, case)
        out["tune"] = rows
    held = pick_cases(table_cases("held", quick), names)
    print("\n## Held-out cases (not used for any choice)")
    shown = list(variants)[:3] + [SPLIT_BOXES]
    rows = run_table(held, {k: variants[k] for k in shown} if not quick else variants)
    print_case_table(rows, "held-out cases: default vs KMeans+MV3 (same run)",
                     columns=tuple(shown))
    print_variant_table(rows, "held-out cases: the default and three alternatives")
    out["held"] = rows
    return out


def _seed_list(text: str, flag: str, ap) -> list[int]:
    """'1,2,3' or '4-16' or 'none' → seeds."""
    if text.strip().lower() in ("", "none"):
        return []
    out = []
    try:
        for part in text.split(","):
            if "-" in part.strip()[1:]:
                a, b = part.split("-", 1)
                out += list(range(int(a), int(b) + 1))
            elif part.strip():
                out.append(int(part))
    except ValueError:
        ap.error(f"{flag} {text!r} must be comma-separated integers or ranges such as 4-16")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="tiny smoke run (n=24, one setting)")
    ap.add_argument("--n", type=int, default=96, help="phantom size per axis (default 96)")
    ap.add_argument("--seeds", default="1,2,3",
                    help="comma-separated phantom seeds for the full variant table (default "
                         "1,2,3); each draws new organ and lesion geometry, texture, bias field "
                         "and noise")
    ap.add_argument("--check-seeds", default="4-16",
                    help="more seeds on which only the default and the baselines run "
                         "(default 4-16; 'none' to skip)")
    ap.add_argument("--no-ct", action="store_true", help="skip the real CT and MR tables")
    ap.add_argument("--json", help="also write all numbers to this JSON file")
    ap.add_argument("--table", choices=("real", "phantoms", "all"), default="real",
                    help="real (default): the real-scan table — tuning cases with every "
                         "variant, then the held-out cases; phantoms: the earlier phantom "
                         "variant tables (seeds, check seeds, 2D, CT/MR clusters); all: both "
                         "(--quick runs both, tiny)")
    ap.add_argument("--held-out-only", action="store_true",
                    help="real table: only the held-out cases")
    ap.add_argument("--tuning-only", action="store_true",
                    help="--split-rules: only the tuning cases (choose first, then run "
                         "--held-out-only)")
    ap.add_argument("--cases", help="real table / split rules: only the cases whose name "
                                    "contains one of these comma-separated words (e.g. "
                                    "'nuclei,shared CT')")
    ap.add_argument("--split-rules", action="store_true",
                    help="instead of the variant table: the epsilon split's rules "
                         "(benchmarks/split_rules.py) on the tuning, then the held-out cases")
    args = ap.parse_args(argv)
    names = [n.strip() for n in args.cases.split(",") if n.strip()] if args.cases else None
    table = "all" if args.quick else args.table
    real_rows = None
    t0 = time.perf_counter()
    if args.split_rules:
        rows = run_split_rules(names, held_only=args.held_out_only,
                               tuning_only=args.tuning_only)
        print(f"\n(total {time.perf_counter() - t0:.1f} s)")
        if args.json:
            Path(args.json).write_text(json.dumps({"split_rules": rows}, indent=2,
                                                  default=float))
        return 0
    if table in ("real", "all"):
        real_rows = run_real_table(args.quick, held_only=args.held_out_only, names=names)
    if table == "real":
        print(f"\n(total {time.perf_counter() - t0:.1f} s)")
        if args.json:
            Path(args.json).write_text(json.dumps({"real": real_rows}, indent=2, default=float))
        return 0
    seeds = _seed_list(args.seeds, "--seeds", ap)
    check = _seed_list(args.check_seeds, "--check-seeds", ap)
    n = 24 if args.quick else args.n
    settings = ["medium"] if args.quick else list(SETTINGS)
    if args.quick:
        seeds, check = seeds[:1], check[:1]
    rows = []
    for seed in seeds:
        seed_rows = run_phantoms(n, settings, args.quick, seed)
        print_phantom_table(seed_rows, n)
        rows += seed_rows
    worst = print_summary(rows) if rows else None
    held = []
    for seed in check:
        held += run_phantoms(n, settings, args.quick, seed, default_only=True)
    worst_held = None
    if held:
        print(f"\n## check seeds {args.check_seeds}: the default against the best baseline")
        worst_held = print_summary(held)
        print("\nall seeds: won {} of {} (seed, setting) runs".format(*wins(rows + held)))
    flat = None if args.quick else run_2d()
    ct = mr = None
    if not (args.quick or args.no_ct):
        ct = {k: run_ct(k) for k in (5, 6)}
        mr = run_mr()
    print(f"\n(total {time.perf_counter() - t0:.1f} s)")
    if args.json:
        Path(args.json).write_text(json.dumps({"phantom": rows, "held_out": held,
                                               "worst_margin": worst,
                                               "worst_margin_held_out": worst_held,
                                               "phantom_2d": flat, "ct": ct, "mr": mr,
                                               "real": real_rows},
                                              indent=2, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
