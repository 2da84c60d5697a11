"""Hash every label array a grow method returns under ``interactive_bench``'s protocol (the
initial seeds, R = 5 correction rounds and the NoC rounds), to check that a change leaves
the labels of grows without a barrier unchanged: run it on two trees (a ``git archive`` of each
commit, ``PYTHONPATH`` at its package copy) and compare the lines it prints.

    nice -n 10 python3 -m evaluation.barrier_hashes --cases "shared CT organs,lung1 CT lesion"

Prints one line per case (arrays hashed, SHA-256 over all of them in order, Dice by round) and
a last line over every case; the benchmark never sets a barrier, nor does this.
"""

from __future__ import annotations

import argparse
import hashlib

import numpy as np


def hashing(factory, digests):
    """``factory`` (interactive_bench's ``factory(image, spacing) -> grow(seeds)``) whose grows
    append the SHA-256 of each returned label array (its dtype and shape included) to
    ``digests``."""
    def make(img, spacing):
        grow = factory(img, spacing)

        def hashed(seeds):
            out = np.ascontiguousarray(grow(seeds))
            h = hashlib.sha256(f"{out.dtype}{out.shape}".encode())
            h.update(out.tobytes())
            digests.append(h.hexdigest())
            return out
        return hashed
    return make


def main(argv=None) -> int:
    from benchmarks import interactive_bench as ib

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", required=True, help="comma-separated case names or one group")
    ap.add_argument("--method", default=None, help="a tagcast grow method (default: the default)")
    args = ap.parse_args(argv)
    names = ib.case_names([c.strip() for c in args.cases.split(",")])
    tuning, held, _ = ib.cases(names=names, report=lambda *a: None)
    for nth in ("second", "third", "fourth", "fifth", "sixth", "seventh", "eighth", "ninth"):
        more, _ = getattr(ib, f"{nth}_held_out_cases")(names=names, report=lambda *a: None)
        held.update(more)
    method = args.method or ib.GROW_DEFAULT_METHOD
    every = hashlib.sha256()
    total = 0
    for name, case in {**tuning, **held}.items():
        digests = []
        res = ib.run_protocol(hashing(ib._tagcast(method), digests), case, rounds=5,
                              noc_cap=ib.NOC_CAP)
        joined = hashlib.sha256("".join(digests).encode()).hexdigest()
        every.update(joined.encode())
        total += len(digests)
        print(f"{name}: {len(digests)} arrays, sha256 {joined[:16]}, dice {res['dice']}",
              flush=True)
    print(f"all: {total} arrays over {len(tuning) + len(held)} cases, method {method}, "
          f"sha256 {every.hexdigest()[:16]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
