"""The epsilon split's rule, chosen on the real-scan table's tuning cases (issue 21, third round).

Each case is segmented once with the split (and the neck split) off; every rule below is then
applied to those same labels, followed by the neck split where the case's modality runs it —
exactly what phase 1.6's end does (``segment_quality.SplitRule``), so the rules differ only in
the split.  Rules:

* ``ε N mm`` — the absolute rule (nearest voxels within N mm; the default before: 5 mm);
* ``ε min(5 mm, N voxels)`` — epsilon in voxels where N voxel spacings (the finest axis) are
  less than 5 mm;
* ``ε 5 mm, ≤ F × radius`` — relative to the parts' own size: two parts join only when also
  within F × the smaller part's equivalent radius (``split.epsilon_split(radius_fraction=F)``;
  F = 0.2 is the default since this table, ``SegmentParams.split_radius_fraction``);
* ``bounding boxes`` — the rule before the voxel distance; ``no split``.

    python3 -m benchmarks.segment_quality --split-rules              # tuning, then held out
    python3 -m benchmarks.segment_quality --split-rules --cases nuclei
"""

from __future__ import annotations

import sys
import time

import numpy as np

#: rule name → epsilon_split keyword arguments; "epsilon_voxels" is turned into epsilon_mm per
#: case; None = no split.
RULES = {
    "ε 5 mm (before)": dict(epsilon_mm=5.0),
    "bounding boxes, ε 5 mm": dict(epsilon_mm=5.0, distance="boxes"),
    "no split": None,
    "ε 1 mm": dict(epsilon_mm=1.0),
    "ε 3 mm": dict(epsilon_mm=3.0),
    "ε 8 mm": dict(epsilon_mm=8.0),
    "ε min(5 mm, 1.5 voxels)": dict(epsilon_mm=5.0, epsilon_voxels=1.5),
    "ε min(5 mm, 2 voxels)": dict(epsilon_mm=5.0, epsilon_voxels=2.0),
    "ε min(5 mm, 3 voxels)": dict(epsilon_mm=5.0, epsilon_voxels=3.0),
    "ε 5 mm, ≤ 0.1 × radius": dict(epsilon_mm=5.0, radius_fraction=0.1),
    "ε 5 mm, ≤ 0.2 × radius (default since)": dict(epsilon_mm=5.0, radius_fraction=0.2),
    "ε 5 mm, ≤ 0.25 × radius": dict(epsilon_mm=5.0, radius_fraction=0.25),
    "ε 5 mm, ≤ 0.5 × radius": dict(epsilon_mm=5.0, radius_fraction=0.5),
    "ε 5 mm, ≤ 1 × radius": dict(epsilon_mm=5.0, radius_fraction=1.0),
    "ε 8 mm, ≤ 0.5 × radius": dict(epsilon_mm=8.0, radius_fraction=0.5),
}


def _split_kwargs(rule, spacing):
    kw = dict(rule)
    n = kw.pop("epsilon_voxels", None)
    if n is not None:
        kw["epsilon_mm"] = min(kw["epsilon_mm"], n * min(spacing))
    return kw


def run_rules(cases, rules=None) -> list:
    """Rows ``{case, real, method, score, per, metric, objects}``: the baseline, the full
    default pipeline (``default``, as a check that the rows reproduce it) and every rule."""
    from benchmarks.segment_quality import BASELINE
    from tagcast.segmentation import SegmentParams, segment
    from tagcast.segmentation.modality import resolve_params
    from tagcast.segmentation.necks import split_necks
    from tagcast.segmentation.split import epsilon_split

    rules = RULES if rules is None else rules
    rows = []
    for case in cases:
        base, per = case.baseline()
        row = dict(case=case.name, real=case.real, metric=case.metric)
        rows.append(dict(row, method=BASELINE, score=base, per=per))
        p = SegmentParams()
        t0 = time.process_time()
        res = segment(case.image, k=case.k, params=p, spacing=case.spacing)
        sc, per = case.score(res.labels)
        rows.append(dict(row, method="default", score=sc, per=per, objects=len(res.objects),
                         modality=res.report.modality, cpu_s=time.process_time() - t0))
        bare = segment(case.image, k=case.k, params=p.replace(epsilon_mm=None, necks=False),
                       spacing=case.spacing)
        full = resolve_params(p, bare.report.modality)
        for name, rule in rules.items():
            lab = bare.labels
            if rule is not None:
                lab = epsilon_split(lab, spacing=case.spacing, min_fraction=full.split_min_fraction,
                                    min_voxels=full.split_min_voxels,
                                    **_split_kwargs(rule, case.spacing))[0]
            if full.necks:
                lab = split_necks(lab, spacing=case.spacing, depth_mm=full.neck_depth_mm,
                                  min_voxels=full.split_min_voxels)[0]
            sc, per = case.score(lab)
            n_obj = len(np.unique(lab)) - (1 if (lab == 0).any() else 0)
            rows.append(dict(row, method=name, score=sc, per=per, objects=n_obj,
                             modality=bare.report.modality))
        print(f"  ({case.name}: done)", file=sys.stderr, flush=True)
    return rows


def print_rule_table(rows, title):
    """Per case × rule scores, then per rule mean / worst and the margin over the baseline."""
    from benchmarks.segment_quality import BASELINE, _get

    cases = list(dict.fromkeys(r["case"] for r in rows))
    methods = [m for m in dict.fromkeys(r["method"] for r in rows) if m != BASELINE]
    print(f"\n### {title}: every case\n")
    print("| case | metric | " + " | ".join(methods) + f" | {BASELINE} |")
    print("|---|---|" + "---|" * len(methods) + "---|")
    for c in cases:
        b = _get(rows, c, BASELINE)
        metric = "best object" if b["metric"] == "objects" else "tissue"
        print(f"| {c} | {metric} | " + " | ".join(f"{_get(rows, c, m)['score']:.3f}"
                                                  for m in methods) + f" | {b['score']:.3f} |")
    base = {c: _get(rows, c, BASELINE)["score"] for c in cases}
    print(f"\n### {title}: per rule\n")
    print("| rule | mean | worst | mean − baseline | worst − baseline | object cases: mean | "
          "won vs baseline |")
    print("|---|---|---|---|---|---|---|")
    for m in [BASELINE] + methods:
        sub = [r for r in rows if r["method"] == m]
        sc = [r["score"] for r in sub]
        mg = [r["score"] - base[r["case"]] for r in sub]
        ob = [r["score"] for r in sub if r["metric"] == "objects"]
        print(f"| {m} | {np.mean(sc):.3f} | {min(sc):.3f} | {np.mean(mg):+.3f} | "
              f"{min(mg):+.3f} | {np.mean(ob) if ob else float('nan'):.3f} | "
              f"{sum(x > 0 for x in mg)} of {len(mg)} |")
