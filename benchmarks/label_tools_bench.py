"""The label-editing tools (tagcast.segmentation.editing) at volume sizes: CPU seconds and peak
RSS growth of each, next to a plain scipy / numpy way of the same result in the same run.

    python3 -m benchmarks.label_tools_bench              # 128³ and 256³, 20 ball objects
    python3 -m benchmarks.label_tools_bench --sizes 32   # the smoke run the tests do
    python3 -m benchmarks.label_tools_bench --fill-quality   # Fill between slices vs ITK

Each row: the tool's CPU s, the reference's CPU s (margin: a brute-force ball dilation;
hollow: object minus a ball erosion; stats: a boolean mask and numpy reductions per object;
smoothing median: scipy's median filter of the whole volume's mask; fill between slices: none
here — ITK's filter is compared for quality in the tests), the ratio, and the RSS growth of the
tool (resource.getrusage in a fresh child process per size, so the peaks do not mix).  The
figures set ``BACKGROUND_VOXELS`` in ``app/viewer/editor/label_tools.py``.

``--fill-quality``: Fill between slices on shapes drawn on every 5th axial slice of 64³ (a
ball, a torus whose slices go from two regions to a ring, a C turning in place, two blobs
merging, a tilted cylinder): Dice to the truth between the first and last drawn slice for
tagcast and for ITK's MorphologicalContourInterpolator (``pip install
itk-morphologicalcontourinterpolation``, in the bench extra) on the same slices.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time


def _scene(n: int, objects: int = 20):
    import numpy as np

    rng = np.random.default_rng(0)
    img = rng.normal(0, 50, (n, n, n)).astype(np.int16)
    lab = np.zeros((n, n, n), np.uint8)
    z, y, x = np.ogrid[:n, :n, :n]
    for v in range(1, objects + 1):
        c = rng.integers(n // 8, n - n // 8, 3)
        r = rng.integers(max(2, n // 32), max(3, n // 10))
        lab[((z - c[0]) ** 2 + (y - c[1]) ** 2 + (x - c[2]) ** 2) < r * r] = v
    return img, lab


def fill_shapes(n: int = 64) -> dict:
    """The Fill-between-slices test shapes (boolean 3D arrays, slices along axis 0)."""
    import numpy as np

    z, y, x = np.mgrid[:n, :n, :n].astype(float)
    m = n / 2
    ang, rad = np.arctan2(y - m, x - m), np.hypot(x - m, y - m)
    c = 10 - z / 6
    return {
        "ball": ((z - m + 0.7) ** 2 + (y - m + 0.1) ** 2 + (x - m + 1.3) ** 2) <= 20 ** 2,
        "torus": ((np.hypot(x - m, z - m) - 18) ** 2 + (y - m) ** 2) <= 49,
        "twisted C": (rad > 10) & (rad < 20) & (np.cos(ang - z / 20) < 0.7) & (z > 8) & (z < n - 8),
        "merging": ((((x - m - c) ** 2 + (y - m) ** 2) < 64) | (((x - m + c) ** 2 + (y - m) ** 2) < 64))
        & (z > 4) & (z < n - 4),
        "tilted": (((x - 12 - z * 0.6) ** 2 + (y - m) ** 2) < 64) & (z > 4) & (z < n - 4),
    }


def drawn_every(truth, step: int = 5):
    """(labels with the truth on every ``step``-th slice as 1, the truth cut to the drawn range)."""
    import numpy as np

    lab = np.zeros(truth.shape, np.uint8)
    lab[::step][truth[::step]] = 1
    drawn = [k for k in range(0, truth.shape[0], step) if truth[k].any()]
    cut = truth.copy()
    cut[:drawn[0]] = False
    cut[drawn[-1] + 1:] = False
    return lab, cut


def _dice(a, b) -> float:
    return float(2 * (a & b).sum() / (a.sum() + b.sum()))


def fill_quality() -> list[dict]:
    """Dice of tagcast's and ITK's interpolation per shape (ITK None when not installed)."""
    import os

    from tagcast.segmentation.editing import fill_between_slices

    try:
        import itk
    except ImportError:
        itk = None
    rows = []
    for name, truth in fill_shapes().items():
        lab, cut = drawn_every(truth)
        ours = _dice(fill_between_slices(lab, axis=0) == 1, cut)
        ref = None
        if itk is not None:
            out = itk.morphological_contour_interpolator(itk.image_from_array(lab), axis=2)
            ref = _dice(itk.array_from_image(out) == 1, cut)
        rows.append({"shape": name, "tagcast": round(ours, 3), "itk": None if ref is None else round(ref, 3)})
    print(json.dumps(rows), flush=True)
    os._exit(0)   # ITK 5.4 can abort while the interpreter shuts down; the rows are printed


def _cpu(fn):
    t = time.process_time()
    fn()
    return time.process_time() - t


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def measure(n: int) -> list[dict]:
    """The rows for one size (run in a child process by :func:`main`)."""
    import numpy as np
    from scipy import ndimage as ndi
    from tagcast.segmentation import editing
    from tagcast.segmentation.editing._validate import ball

    img, lab = _scene(n)
    big = int(np.bincount(lab.ravel())[1:].argmax()) + 1
    sparse = lab.copy()
    sparse[:, :, [k for k in range(n) if k % 5]] = 0
    mm = 3.0

    def ref_stats():
        for v in range(1, int(lab.max()) + 1):
            sel = img[lab == v]
            if sel.size:
                sel.mean(), sel.std(), sel.min(), sel.max()

    cases = [
        ("margin +3 mm", lambda: editing.margin(lab, big, mm),
         lambda: ndi.binary_dilation(lab == big, structure=ball(mm, (1, 1, 1)))),
        ("hollow 3 mm", lambda: editing.hollow(lab, big, mm),
         lambda: (lab == big) & ~ndi.binary_erosion(lab == big, structure=ball(mm, (1, 1, 1)))),
        ("smooth median 3 mm", lambda: editing.smooth(lab, big, method="median", mm=mm),
         lambda: ndi.median_filter((lab == big).view(np.uint8), footprint=ball(1.5, (1, 1, 1)))),
        ("smooth joint σ 1.5 mm", lambda: editing.smooth(lab, method="joint", mm=1.5), None),
        ("fill between slices (every 5th)", lambda: editing.fill_between_slices(sparse, axis=2), None),
        ("stats without surface", lambda: editing.object_stats(lab, img, surface=False), ref_stats),
        ("stats with surface", lambda: editing.object_stats(lab, img), None),
    ]
    rows = []
    for name, tool, ref in cases:
        rss0 = _rss_mb()
        t_tool = _cpu(tool)
        grew = _rss_mb() - rss0
        t_ref = _cpu(ref) if ref is not None else None
        rows.append({"n": n, "tool": name, "cpu_s": round(t_tool, 3),
                     "ref_cpu_s": None if t_ref is None else round(t_ref, 3),
                     "rss_growth_mb": round(grew, 1)})
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python3 -m benchmarks.label_tools_bench",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[128, 256], help="edge lengths (voxels)")
    ap.add_argument("--fill-quality", action="store_true",
                    help="Fill between slices on five shapes, tagcast next to ITK (Dice)")
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--child-quality", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child_quality:
        fill_quality()
    if args.child is not None:
        print(json.dumps(measure(args.child)))
        return 0
    if args.fill_quality:
        res = subprocess.run([sys.executable, "-m", "benchmarks.label_tools_bench", "--child-quality"],
                             capture_output=True, text=True, timeout=1800)
        rows = json.loads(res.stdout.splitlines()[-1])
        print(f"{'shape (every 5th slice, 64³)':<30} {'tagcast':>8} {'ITK':>8}")
        for r in rows:
            itk = "n/a" if r["itk"] is None else f"{r['itk']:.3f}"
            print(f"{r['shape']:<30} {r['tagcast']:>8.3f} {itk:>8}")
        return 0
    print(f"{'size':>6}  {'tool':<32} {'CPU s':>8} {'ref CPU s':>10} {'ratio':>7} {'RSS +MB':>8}")
    for n in args.sizes:
        res = subprocess.run([sys.executable, "-m", "benchmarks.label_tools_bench", "--child", str(n)],
                             capture_output=True, text=True, timeout=1800)
        if res.returncode != 0:
            sys.stderr.write(res.stderr[-2000:])
            return 1
        for r in json.loads(res.stdout.splitlines()[-1]):
            ref = "" if r["ref_cpu_s"] is None else f"{r['ref_cpu_s']:.3f}"
            ratio = "" if not r["ref_cpu_s"] else f"{r['cpu_s'] / r['ref_cpu_s']:.2f}"
            print(f"{str(n) + '³':>6}  {r['tool']:<32} {r['cpu_s']:>8.3f} {ref:>10} {ratio:>7} "
                  f"{r['rss_growth_mb']:>8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
