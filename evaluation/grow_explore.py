"""Grow from seeds on the shared CT: what limits the organs' Dice, and candidates that did not help.

``grow_bench`` gives the side-by-side table of the kept methods; this script keeps the evidence
behind docs/grow.md's "Targets" section re-runnable (the shared CT only; it says so and stops
when /work/shared/data/totalseg is absent):

1. **The protocol's background.**  The geodesic grow, GrowCut and the marker watershed with
   the background dots of :func:`grow_cases.draw_seeds` at their default distance (more than 5
   voxels from every labelled voxel, almost all outside the body) and closer (3, 2 voxels), so
   that some fall in the body's unlabelled tissue — what a user's few background dabs buy.
2. **A pixel classifier on the seeds** (as ilastik's pixel classification): a random forest
   (scikit-learn, the bench extra) on 11 filter responses (intensity; Gaussian, gradient
   magnitude and Laplacian of Gaussian at σ 1, 2, 4 voxels; local std), trained on the seed
   voxels; the arg-max, and the arg-max kept only where connected to the object's own seeds.
3. **Soft intensity costs + a global level**: the geodesic flood with ``λ · z²`` added to the
   relief (z = the voxel's smoothed intensity in robust standard deviations of the object's
   seeds), and every voxel whose path cost exceeds a level ``c`` given to the background.
4. **The random walker on windowed HU** (clipped to −200…300 so that air does not set β's
   scale), β 130 and 1000.
5. **Hessian terms on the flood's relief**, on the CT and the four synthetic cases: the
   geodesic grow with ``w_v · max(λ₁, 0) + w_r · max(−λ₃, 0)`` added to its gradient relief
   (Hessian eigenvalues at σ 1 voxel, λ₁ ≥ λ₂ ≥ λ₃, times σ², in noise units): dark valleys and
   bright ridges become walls, as the gaps between touching nuclei and the thin fat planes
   between organs are.
6. **Ensembles on the CT**: a voxel-wise majority vote of the geodesic grown at relief σ 0.5,
   0.6, 0.7 × intensity band off, 5, 8 (nine grows), and — as an upper bound that peeks at the
   truth — the best of those nine per organ.

    python3 -m evaluation.grow_explore          # about 50 CPU seconds
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy import ndimage as ndi

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from tagcast.segmentation import grow as grow_module  # noqa: E402

from benchmarks import grow_cases as gc  # noqa: E402
from benchmarks.grow_bench import dice_per_object, run_method  # noqa: E402


def _row(name, dice):
    print(f"| {name} | {dice.mean():.3f} | {int((dice > 0.7).sum())} of {dice.size} |")


def background_distance(img, truth, spacing, occupied):
    for far in (5, 3, 2):
        seeds = gc.draw_seeds(truth, occupied=occupied, far=far)
        dots = int((seeds == gc.BACKGROUND).sum())
        for method in ("geodesic", "growcut", "watershed"):
            _row(f"background dots > {far} voxels away ({dots} dots): {method}",
                 dice_per_object(run_method(method, img, seeds, spacing), truth))


def _filter_responses(img):
    responses = [img]
    for sigma in (1.0, 2.0, 4.0):
        responses += [ndi.gaussian_filter(img, sigma), ndi.gaussian_gradient_magnitude(img, sigma),
                      ndi.gaussian_laplace(img, sigma)]
    smooth = ndi.gaussian_filter(img, 1.0)
    responses.append(np.sqrt(np.maximum(ndi.gaussian_filter(img * img, 1.0) - smooth ** 2, 0)))
    return np.stack([r.ravel() for r in responses], 1).astype(np.float32)


def pixel_classifier(img, truth, seeds):
    from sklearn.ensemble import RandomForestClassifier

    feats, flat = _filter_responses(img), seeds.ravel()
    painted = flat > 0
    forest = RandomForestClassifier(100, n_jobs=2, random_state=0)
    forest.fit(feats[painted], flat[painted])
    best = forest.classes_[np.argmax(forest.predict_proba(feats), 1)].reshape(img.shape)
    best = np.where(best == gc.BACKGROUND, 0, best)
    _row("pixel classifier (random forest, 11 responses): arg-max", dice_per_object(best, truth))
    connected = np.zeros_like(best)
    for obj in np.unique(truth[truth > 0]):
        parts, _ = ndi.label(best == obj)
        own = np.unique(parts[(seeds == obj) & (parts > 0)])
        connected[np.isin(parts, own)] = obj
    _row("pixel classifier: arg-max connected to the object's seeds",
         dice_per_object(connected, truth))


def soft_costs(img, truth, spacing, seeds):
    grower = grow_module.SeedGrower(img, spacing=spacing, texture_band=None, method="geodesic")
    grower._prepare(lambda f: None, lambda: None)
    values = grow_module._seed_values(seeds, gc.BACKGROUND)
    locked = grower._locked(None, values)
    centres = grower._centres[0]  # bin centres of the smoothed intensity

    def run(weight, level):
        grower._last = None
        plan = grower._plan(grow_module.gf.as_grid(seeds), values, gc.BACKGROUND, locked)
        vals, labels = plan["values"], plan["label"][plan["seed_index"]]
        at_seeds = centres[grower._bins[0, plan["seed_index"]]]
        bg = int(np.searchsorted(vals, gc.BACKGROUND))
        tables = np.zeros_like(plan["tables"])
        for lab in range(len(vals)):
            if lab != bg:
                v = at_seeds[labels == lab]
                med = np.median(v)
                spread = max(1.4826 * np.median(np.abs(v - med)), grower._noise)
                tables[lab, 0] = -weight * np.minimum(((centres - med) / spread) ** 2, 1e4)
        grower._run_front(plan, tables, plan["push"], lambda f: None, lambda: None)
        lab = plan["label"].copy()
        if level is not None:
            lab[(plan["dist"] > level) & (lab != bg)] = bg
        out = np.where(lab >= 0, vals[np.maximum(lab, 0)], 0).reshape(img.shape)
        return dice_per_object(np.where(out == gc.BACKGROUND, 0, out), truth)

    for weight in (0.0, 0.05, 0.2, 1.0):
        for level in (None, 8, 32):
            _row(f"soft intensity cost λ {weight}, background above level "
                 f"{'∞' if level is None else level}", run(weight, level))


def random_walker_windowed(img, truth, seeds):
    from skimage.segmentation import random_walker

    windowed = np.clip(img, -200, 300)
    for beta in (130, 1000):
        out = random_walker(windowed, seeds, beta=beta, mode="cg_mg", tol=1e-2)
        _row(f"random walker, HU clipped to −200…300, β {beta}",
             dice_per_object(np.where(out == gc.BACKGROUND, 0, out), truth))


def hessian_relief():
    from skimage.feature import hessian_matrix, hessian_matrix_eigvals

    cases = {"CT organs": gc.ct_case()}
    cases.update({name: make(n=64) for name, make in gc.SYNTHETIC.items()})
    cases = {name: case for name, case in cases.items() if case is not None}
    print()
    print("| Hessian relief terms (w_v, w_r) | " + " | ".join(cases) + " |")
    print("|---|" + "---|" * len(cases))
    prepared = {}
    for name, (img, truth, spacing, occupied) in cases.items():
        seeds = gc.draw_seeds(truth, occupied=occupied)
        grower = grow_module.SeedGrower(img, spacing=spacing)
        grower._prepare(lambda f: None, lambda: None)
        eig = hessian_matrix_eigvals(hessian_matrix(img.astype(np.float32), sigma=1.0,
                                                    order="rc", use_gaussian_derivatives=True))
        terms = (np.maximum(eig[0], 0).ravel() / grower._noise,
                 np.maximum(-eig[-1], 0).ravel() / grower._noise)
        prepared[name] = (grower, seeds, truth, grower._relief.copy(), terms)
        ws = dice_per_object(run_method("watershed", img, seeds, spacing), truth).mean()
        prepared[name] += (ws,)
    print("| marker watershed | " + " | ".join(f"{p[-1]:.3f}" for p in prepared.values()) + " |")
    for w_valley, w_ridge in ((0, 0), (0.5, 0), (1, 0), (0, 1), (0.5, 1)):
        row = []
        for grower, seeds, truth, relief, (valley, ridge), _ in prepared.values():
            grower._relief = (relief + w_valley * valley + w_ridge * ridge).astype(np.float32)
            grower._last = None
            row.append(dice_per_object(grower.grow(seeds, background=gc.BACKGROUND),
                                       truth).mean())
        print(f"| geodesic + ({w_valley}, {w_ridge}) | " + " | ".join(f"{d:.3f}" for d in row)
              + " |")


def ensembles(img, truth, spacing, seeds):
    grown = [grow_module.grow_from_seeds(img, seeds, background=gc.BACKGROUND, spacing=spacing,
                                         relief_sigma=sigma, intensity_band=band,
                                         method="geodesic")
             for sigma in (0.5, 0.6, 0.7) for band in (None, 5.0, 8.0)]
    stack = np.stack(grown).astype(np.int32)
    values = np.unique(stack)
    votes = np.stack([(stack == v).sum(0) for v in values])
    print()
    print("| ensemble (shared CT) | mean Dice | organs > 0.7 |")
    print("|---|---|---|")
    _row("majority vote of 9 geodesic grows (σ 0.5/0.6/0.7 × band off/5/8)",
         dice_per_object(values[np.argmax(votes, 0)], truth))
    per_organ = np.stack([dice_per_object(g, truth) for g in grown]).max(0)
    _row("best of the 9 per organ (peeks at the truth: an upper bound)", per_organ)


def main(argv=None) -> int:
    case = gc.ct_case()
    if case is None:
        print(f"(no shared CT under {gc.TOTALSEG}: nothing to measure)")
        return 0
    img, truth, spacing, occupied = case
    seeds = gc.draw_seeds(truth, occupied=occupied)
    print("| variant (shared CT, 21 organs) | mean Dice | organs > 0.7 |")
    print("|---|---|---|")
    background_distance(img, truth, spacing, occupied)
    pixel_classifier(img, truth, seeds)
    soft_costs(img, truth, spacing, seeds)
    random_walker_windowed(img, truth, seeds)
    ensembles(img, truth, spacing, seeds)
    hessian_relief()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
