"""Why the watershed wins on small lesions: single-factor A/B of the adaptive grow on tuning-2.

Each variant changes one thing in the default ``adaptive`` grow (or in the benchmark's Sobel
watershed peer) and runs issue 18's correction protocol (``interactive_bench.run_protocol``,
rounds 1…5) on the 15 cases of ``--cases tuning-2`` (never the third held-out group):

- the relief: ``sobel`` (skimage's Sobel magnitude, voxel units), ``vox`` (Gaussian σ 0.6 voxel
  on every axis, spacing ignored), ``floor<F>`` (the spacing-aware σ floored at F voxels per
  axis: ``SeedGrower(relief_floor=F)``), ``mm<F>`` (that, with each derivative divided by its
  axis's spacing in units of the finest);
- the spacing of the steps: ``len1`` (every neighbour step of length 1);
- the smoothed intensity of the path term: ``smoothvox`` (σ 0.6 voxel on every axis);
- the neighbourhood: ``c6``, ``c18``;
- the tie-breaks: ``nomargin`` (the object models' margin set to 0), ``pw<W>`` (the path weight,
  default 0.05), ``refit`` (models refitted and the front restarted every round);
- the watershed peer with one thing changed: ``ws:gauss`` (on tagcast's relief), ``ws:floor``
  (that, floored at 0.5 voxel), ``ws:vox``, ``ws:sobel26`` / ``ws:gauss26`` (26 neighbours).

Variants join with ``+`` (``floor0.5+c6``).  ``--extend`` runs the rounds past 5 as the benchmark
does (drops then over all rounds).  ``--thick`` runs instead the isotropic tuning-2
volumes made thick-sliced (k slices averaged, the truth of the middle one): a check that a
change for thick slices does not lose on thick multi-object scans.  ``--take`` replays the
default's own correction seeds for every variant and reports the share of the error components
the discs were placed in that the variant gets right (how well a disc takes, on the same seeds).

    python3 -m evaluation.grow_relief_ab --variants base,watershed,floor0.3,c6,nomargin
    python3 -m evaluation.grow_relief_ab --variants base,ws:gauss,ws:floor --cases "lung1 CT lesion"
    python3 -m evaluation.grow_relief_ab --variants base,floor0.3,floor0.5 --thick --extend
    python3 -m evaluation.grow_relief_ab --variants base,watershed,c6,nomargin --take

docs/grow.md ("Why the watershed wins on small lesions, measured") has the tables.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from pathlib import Path

import numpy as np
from scipy import ndimage as ndi

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from tagcast.segmentation import SeedGrower  # noqa: E402
from tagcast.segmentation import grow as G  # noqa: E402
from tagcast.segmentation import grow_features as gf  # noqa: E402

from benchmarks import grow_cases as gc  # noqa: E402
from benchmarks import grow_corrections as gcr  # noqa: E402
from benchmarks import interactive_bench as ib  # noqa: E402

BG = ib.BG
THICK = (("shared CT organs", 2), ("shared MR organs", 2), ("MNI T1 grey/white", 3), ("3D nuclei", 2),
         ("synthetic: lesion in organ", 4), ("synthetic: 3D nuclei", 3),
         ("synthetic: touching equal mean", 4), ("synthetic: voronoi cells B", 3))


def parse(name):
    """Variant name → options dict (see the module doc)."""
    opts = {}
    for part in name.split("+"):
        if part == "base":
            continue
        for prefix, key in (("floor", "floor"), ("mm", "mm"), ("pw", "pw")):
            if part.startswith(prefix) and part[len(prefix):].replace(".", "", 1).isdigit():
                opts[key] = float(part[len(prefix):])
                break
        else:
            simple = {"sobel": ("relief", "sobel"), "vox": ("relief", "vox"),
                      "len1": ("len1", True), "smoothvox": ("smoothvox", True),
                      "c6": ("conn", 6), "c18": ("conn", 18), "nomargin": ("nomargin", True),
                      "refit": ("refit", True)}
            if part not in simple:
                raise SystemExit(f"grow_relief_ab: error: unknown variant part {part!r}")
            key, value = simple[part]
            opts[key] = value
    return opts


class _Variant(SeedGrower):
    """The default grower with one factor changed (``opts``), measured, not shipped."""
    opts: dict = {}

    def _prepare_adaptive(self, noise, tick, check):
        super()._prepare_adaptive(noise, tick, check)
        o, img = self.opts, self._img
        relief = None
        if o.get("relief") == "sobel":
            from skimage.filters import sobel
            relief = sobel(img)
        elif o.get("relief") == "vox":
            relief = ndi.gaussian_gradient_magnitude(img, 0.6)
        elif "mm" in o:
            sig = np.maximum(gf.sigmas(self.spacing, 0.6), o["mm"])
            rel = np.asarray(self.spacing, float) / min(self.spacing)
            relief = np.sqrt(sum((ndi.gaussian_filter(img, sig, order=[int(a == ax) for a in range(3)])
                                  / rel[ax]) ** 2 for ax in range(3)))
        if relief is not None:
            self._ir[:, 1] = relief.astype(np.float32).ravel() / noise
        if o.get("smoothvox"):
            self._ir[:, 0] = ndi.gaussian_filter(img, 0.6).astype(np.float32).ravel() / noise

    def _prepare(self, tick, check):
        first = self._noise is None
        super()._prepare(tick, check)
        if first and self.opts.get("len1"):
            self.spacing = np.ones(3)   # after the filters: only the front's step lengths see it

    def _plan(self, *a, **k):
        run = super()._plan(*a, **k)
        if self.opts.get("nomargin") and not run["incremental"]:
            run["tables"] = np.zeros_like(run["tables"])
        return run

    def _can_continue(self, *a):
        return False if self.opts.get("refit") else super()._can_continue(*a)


def adaptive_factory(name):
    """A benchmark factory (image, spacing) → grow(seeds) for an adaptive variant."""
    o = parse(name)
    cls = type("Variant", (_Variant,), {"opts": o})

    def make(img, spacing):
        g = cls(img, spacing=spacing, method="adaptive", connectivity=o.get("conn"),
                relief_floor=o.get("floor"))

        def grow(seeds):
            weight = G.PATH_WEIGHT
            G.PATH_WEIGHT = o.get("pw", weight)
            try:
                return g.grow(seeds, background=BG if (seeds == BG).any() else None)
            finally:
                G.PATH_WEIGHT = weight
        return grow
    return make


def watershed_factory(kind):
    """skimage's marker watershed on another relief or neighbourhood."""
    def make(img, spacing):
        from skimage.filters import sobel
        from skimage.segmentation import watershed
        img = np.asarray(img, np.float32)
        sig = np.asarray(gf.sigmas(spacing, 0.6))
        relief = {"gauss": lambda: ndi.gaussian_gradient_magnitude(img, sig),
                  "floor": lambda: ndi.gaussian_gradient_magnitude(img, np.maximum(sig, 0.5)),
                  "vox": lambda: ndi.gaussian_gradient_magnitude(img, 0.6),
                  "sobel": lambda: sobel(img)}[kind.replace("26", "")]()
        conn = 3 if kind.endswith("26") else 1

        def grow(seeds):
            out = watershed(relief, markers=seeds, connectivity=conn)
            return np.where(out == BG, 0, out)
        return grow
    return make


def factory(name):
    if name == "watershed":
        return ib._watershed
    if name.startswith("ws:"):
        return watershed_factory(name[3:])
    return adaptive_factory(name)


def tuning2_cases(names=None):
    tuning, held, _ = ib.cases(names=names, report=lambda *a: None)
    second, _ = ib.second_held_out_cases(names=names, report=lambda *a: None)
    return {**tuning, **held, **second}


def thick_cases():
    """The isotropic tuning-2 volumes with k slices averaged into one (truth: the middle one)."""
    every = tuning2_cases([n for n, _ in THICK])
    out = {}
    for name, k in THICK:
        if name not in every:
            continue
        img, truth, sp, occ = every[name]
        n = img.shape[2] // k * k
        im = img[:, :, :n].reshape(*img.shape[:2], n // k, k).mean(axis=3).astype(np.float32)
        oc = None if occ is None else \
            np.ascontiguousarray(occ[:, :, :n].reshape(*occ.shape[:2], n // k, k).any(axis=3))
        out[f"thick{k}: {name}"] = (im, np.ascontiguousarray(truth[:, :, k // 2:n:k]),
                                    tuple(sp[:2]) + (sp[2] * k,), oc)
    return out


def take_shares(case, variants):
    """Per variant: (share of the default's disc components it gets right, mean Dice), on the
    default's own correction seeds of rounds 1…5."""
    img, truth, sp, occ = case
    ids = [int(i) for i in np.unique(truth) if i != 0]
    offsets = ib._disc_offsets(sp)
    seeds0 = gc.draw_seeds(truth, occupied=occ)
    base = adaptive_factory("base")(img, sp)
    pred, seeds, rounds = base(seeds0), seeds0, []
    for _ in range(5):
        comps = gcr.disc_components(pred, truth, ids, sp)
        seeds, _ = ib.add_corrections(seeds, pred, truth, ids, sp, offsets)
        pred = base(seeds)
        rounds.append((seeds.copy(), comps))
    out = {}
    for v in variants:
        grow = factory(v)(img, sp)
        grow(seeds0)
        fixed, dice = [], []
        for s, comps in rounds:
            res = grow(s)
            if comps:
                fixed.append(gcr.fixed_share(res, truth, comps))
            dice.append(float(ib.dice_per_object(res, truth, ids).mean()))
        out[v] = (float(np.mean(fixed)) if fixed else float("nan"), float(np.mean(dice)))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--variants", default="base,watershed,floor0.3")
    ap.add_argument("--cases", default=None, help="';'-separated case names (default tuning-2)")
    ap.add_argument("--thick", action="store_true", help="the thick-sliced derived cases instead")
    ap.add_argument("--take", action="store_true", help="disc take shares on the default's seeds")
    ap.add_argument("--extend", action="store_true",
                    help="rounds past 5 while under 0.90, as the benchmark runs them (drops over all)")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    variants = args.variants.split(",")
    for v in variants:
        factory(v)   # unknown parts fail here, before any case loads
    names = args.cases.split(";") if args.cases else None
    chosen = thick_cases() if args.thick else tuning2_cases(names)
    results = {}
    c0 = time.process_time()
    for cname, case in chosen.items():
        if args.take:
            shares = take_shares(case, variants)
            results[cname] = shares
            print(f"{cname}: " + "; ".join(f"{v} {100 * s:.0f} % / Dice {d:.3f}"
                                         for v, (s, d) in shares.items()), flush=True)
            continue
        results[cname] = {}
        for v in variants:
            r = ib.run_protocol(factory(v), case, rounds=5, noc_cap=10, extend=args.extend)
            results[cname][v] = r
            print(f"{cname:34s} {v:22s} Dice r0 {r['dice'][0]:.3f} r5 {r['dice'][5]:.3f} "
                  f"drops {r['drops']}", flush=True)
    if not args.take:
        for v in variants:
            r0 = np.mean([results[c][v]["dice"][0] for c in results])
            r5 = np.mean([results[c][v]["dice"][5] for c in results])
            drops = sum(results[c][v]["drops"] for c in results)
            print(f"mean over {len(results)} cases  {v:22s} Dice r0 {r0:.4f} r5 {r5:.4f} "
                  f"drops ({'all rounds run' if args.extend else 'rounds 1-5'}) {drops}")
    print(f"CPU {time.process_time() - c0:.1f} s, peak RSS "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
    if args.json:
        args.json.write_text(json.dumps(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
