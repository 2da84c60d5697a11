"""The `candl` study (docs/grow.md "A vote the helpers must earn"): the gated vote at several
trust levels beside `adaptive`, each case through `interactive_bench.run_protocol` (5 rounds and
the NoC extension, as the benchmark runs them), in one process.

    python3 -m evaluation.grow_candl_study --cases tuning-7 --trust 0,0.5,0.7,0.8 --json out.json

Only `--cases` groups the benchmark knows; the study is for the tuning cases (JUDGE8).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from benchmarks import interactive_bench as ib
from tagcast.segmentation import SeedGrower
from tagcast.segmentation.grow_candl import CandlGrow


def candl_factory(trust, base_method=None):
    """A benchmark factory of the gated vote at ``trust``."""
    def make(img, spacing):
        body = CandlGrow(SeedGrower, img, spacing=spacing, trust=trust, base_method=base_method)

        def grow(seeds):
            values = [int(v) for v in np.unique(seeds) if v != 0]
            return body.grow(seeds, values, None,
                             background=ib.BG if (seeds == ib.BG).any() else None)
        return grow
    return make


def load_cases(names):
    """name → case tuple for a ``--cases`` list, every group's loader asked."""
    names = ib.case_names(names)
    t, h, _ = ib.cases(False, names)
    out = {**t, **h}
    for f in (ib.second_held_out_cases, ib.third_held_out_cases, ib.fourth_held_out_cases,
              ib.fifth_held_out_cases, ib.sixth_held_out_cases, ib.seventh_held_out_cases):
        out.update(f(False, names)[0])
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", required=True)
    ap.add_argument("--trust", default="0.7")
    ap.add_argument("--json")
    ap.add_argument("--lone", action="store_true", help="also the variants whose adaptive "
                    "member is adaptive-lone")
    args = ap.parse_args(argv)
    if "held-out-8" in args.cases:
        raise SystemExit("grow_candl_study: error: held-out-8 is FRESH8's judging group")
    trusts = [float(t) for t in args.trust.split(",")]
    cases = load_cases([c.strip() for c in args.cases.split(",")])
    facs = {"adaptive": ib._tagcast("adaptive")}
    facs.update({f"candl@{t}": candl_factory(t) for t in trusts})
    if args.lone:
        facs.update({f"candl-lone@{t}": candl_factory(t, "adaptive-lone") for t in trusts})
    res = {}
    for cname, case in cases.items():
        res[cname] = {m: ib.run_protocol(f, case, rounds=5, noc_cap=ib.NOC_CAP)
                      for m, f in facs.items()}
        print(f"{cname[:30]:30s} " + "  ".join(
            f"{m.split('@')[-1]}: {r['dice'][0]:.3f}>{r['dice'][5]:.3f}({r['drops']})"
            for m, r in res[cname].items()), flush=True)
    for m in facs:
        d = np.array([[r[m]["dice"][0], r[m]["dice"][5]] for r in res.values()])
        print(f"{m:12s} r0 {d[:, 0].mean():.4f} r5 {d[:, 1].mean():.4f} drops "
              f"{sum(r[m]['drops'] for r in res.values())}  seed changes "
              f"{sum(r[m]['seed_changes'] for r in res.values())}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=1, default=str)
    return 0


if __name__ == "__main__":
    sys.exit(main())
