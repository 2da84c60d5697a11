"""Shaded frame CPU with stored (texture) and computed (in the shader) membership normals.

Issue 19 item 3: ``normals_from="membership_computed"`` keeps no normals texture and computes the
normals where a ray enters an object.  This draws the same shaded frames both ways with one
renderer per scene, the two programs taking turns in one process, and prints the median CPU time
of each (``time.process_time`` of the frame, llvmpipe's threads included; the normals pass of the
stored path is timed apart by the renderer and left out) and their ratio.  Scenes: the shared
TotalSegmentator CT (example_ct_sm + example_seg, when /work/shared/data/totalseg or
``--totalseg DIR`` has it) and the bigvolume_bench phantom at ``--phantom-gb`` (default 0.05);
per-object modes dvr at alpha 1 ("membership"), iso, dvr at alpha 0.3 and contour at 0.6,
membership sampling, shading on.

    python3 -m benchmarks.normals_frames                 # 5 rounds, 512x512
    python3 -m benchmarks.normals_frames --rounds 3 --size 256
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
from pathlib import Path

import numpy as np

CASES = (("membership", "dvr", 1.0), ("iso", "iso", 1.0), ("dvr", "dvr", 0.3), ("contour", "contour", 0.6))


def _ct(folder: Path):
    from tagcast.io import load_labels, load_volume

    vol = load_volume(folder / "example_ct_sm.nii.gz")
    return vol, load_labels(folder / "example_seg.nii.gz", like=vol)


def _phantom(size_gb: float):
    from benchmarks.bigvolume_bench import _slab, shape_for
    from tagcast.model.labels import labels_from_array
    from tagcast.model.volume import Volume

    shape = shape_for(size_gb)
    ct, lab = _slab(shape, 0, shape[2])
    aff = np.diag([0.8, 0.8, 1.0, 1.0])
    return Volume(ct, (0.8, 0.8, 1.0), aff), labels_from_array(lab, affine=aff, spacing=(0.8, 0.8, 1.0))


def _lut(labels, mode: str, alpha: float):
    from tagcast.model.lut import LookupTable, LutEntry

    lut = LookupTable()
    rng = np.random.default_rng(1)
    for v in labels.values[1:]:
        colour = tuple(float(x) for x in rng.uniform(0.3, 1.0, 3))
        lut.set_entry(LutEntry(int(v), f"o{v}", colour + (alpha,), mode=mode))
    return lut


def measure(vol, labels, size: int, rounds: int, out=sys.stdout) -> list[dict]:
    """Median frame CPU ms, stored and computed, for each of :data:`CASES` on one scene."""
    from tagcast.model.camera import OrbitCamera
    from tagcast.model.render_settings import RenderSettings
    from tagcast.renderer.renderer import OffscreenRenderer

    stored = RenderSettings(mode="membership", shading=True)
    both = {"stored": stored, "computed": dataclasses.replace(stored, normals_from="membership_computed")}
    cam = OrbitCamera.framing(vol.affine, vol.data.shape, azimuth=30, elevation=15)
    rows = []
    with OffscreenRenderer(vol, labels, (size, size)) as off:
        for case, mode, alpha in CASES:
            lut = _lut(labels, mode, alpha)
            pictures = {k: off.frame(cam, lut, s).copy() for k, s in both.items()}   # warm-up
            cpu = {k: [] for k in both}
            for i in range(rounds):
                for k in (("stored", "computed") if i % 2 == 0 else ("computed", "stored")):
                    off.frame(cam, lut, both[k])
                    cpu[k].append(off.last_stats.cpu_ms)
            med = {k: statistics.median(v) for k, v in cpu.items()}
            diff = np.abs(pictures["stored"].astype(int) - pictures["computed"].astype(int)).max(-1)
            rows.append({"case": case, **{f"{k}_ms": round(v, 1) for k, v in med.items()},
                         "ratio": round(med["computed"] / med["stored"], 2), "max_diff": int(diff.max())})
            out.write(f"| {case} | {med['stored']:.1f} | {med['computed']:.1f} | "
                      f"{med['computed'] / med['stored']:.2f} | {int(diff.max())} |\n")
            out.flush()
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--size", type=int, default=512, help="square picture edge (default 512)")
    ap.add_argument("--phantom-gb", type=float, default=0.05)
    ap.add_argument("--totalseg", type=Path, default=Path("/work/shared/data/totalseg"))
    args = ap.parse_args(argv)
    scenes = []
    if (args.totalseg / "example_seg.nii.gz").exists():
        scenes.append(("shared CT example_ct_sm", lambda: _ct(args.totalseg)))
    else:
        print(f"(no TotalSegmentator examples in {args.totalseg}: the CT scene is left out)")
    scenes.append((f"bigvolume phantom {args.phantom_gb:g} GB", lambda: _phantom(args.phantom_gb)))
    for name, make in scenes:
        vol, labels = make()
        print(f"\n{name} {'x'.join(map(str, vol.data.shape))}, {len(labels.values) - 1} labels, "
              f"{args.size}^2, median of {args.rounds} rounds")
        print("| case | stored ms CPU | computed ms CPU | computed / stored | max picture diff |")
        print("|---|---:|---:|---:|---:|")
        measure(vol, labels, args.size, args.rounds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
