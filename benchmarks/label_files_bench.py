"""Speed and memory of the clinician label files next to a reference read in the same run.

Rows (each measurement in a fresh subprocess after one warm-up call, so lazy imports and the
page cache count for neither side, and its peak RSS growth is its own):

* MetaImage ``.mha`` read and write of an N³ int16 CT-like volume, zlib-compressed and raw:
  tagcast's reader/writer (``tagcast.io.metaimage``) vs SimpleITK's ``ReadImage``/``WriteImage``
  when SimpleITK is importable (it is not a tagcast dependency; the row says so when absent);
* ``.seg.nrrd`` read and write of N³ labels with S segments through ``load_labels`` /
  ``write_labels`` vs slicerio's ``read_segmentation`` and a plain ``.nrrd`` of the same labels;
* a folder of S binary NIfTI masks (TotalSegmentator's layout) read by ``load_labels`` vs one
  multi-label NIfTI of the same labels.

Printed: wall s, CPU s, peak RSS growth (MB) and the CPU-time ratio to the reference of its row
(the machine is shared: CPU time is the steadier figure).

    python3 benchmarks/label_files_bench.py            # 256³, 20 segments
    python3 benchmarks/label_files_bench.py --quick    # 48³, 6 segments, seconds
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
AFFINE = np.array([[0.8, 0, 0, -100.0], [0, 0.8, 0, -120.0], [0, 0, 1.5, 40.0], [0, 0, 0, 1]])


# ---- inputs ----------------------------------------------------------------------------------
def make_inputs(folder: Path, n: int, segments: int) -> dict[str, Path]:
    """CT-like int16 volume and blob labels with ``segments`` values, in every format measured."""
    import nibabel as nib

    from tagcast.io import metaimage, nrrd_io, seg_nrrd

    rng = np.random.default_rng(0)
    zz, yy, xx = np.meshgrid(*(np.linspace(-1, 1, n),) * 3, indexing="ij")
    ct = (-1000 + 1040 * (xx ** 2 + yy ** 2 < 0.8) + rng.normal(0, 20, (n, n, n))).astype(np.int16)
    labels = np.zeros((n, n, n), np.uint8)
    centres = rng.uniform(-0.7, 0.7, (segments, 3))
    for v, c in enumerate(centres, start=1):  # disjoint-ish balls; later ones win
        labels[(xx - c[0]) ** 2 + (yy - c[1]) ** 2 + (zz - c[2]) ** 2 < 0.04] = v
    paths = {"ct_gz": folder / "ct_gz.mha", "ct_raw": folder / "ct_raw.mha",
             "seg": folder / "labels.seg.nrrd", "nrrd": folder / "labels.nrrd",
             "masks": folder / "masks", "nifti": folder / "labels.nii.gz"}
    metaimage.write(ct, AFFINE, paths["ct_gz"])
    with open(paths["ct_raw"], "wb") as fh:
        fh.write(metaimage.header_text(ct, AFFINE).encode())
        fh.write(np.asfortranarray(ct).tobytes(order="F"))
    seg_nrrd.write(labels, AFFINE, paths["seg"])
    nrrd_io.write(labels, AFFINE, paths["nrrd"])
    nib.save(nib.Nifti1Image(labels, AFFINE), str(paths["nifti"]))
    paths["masks"].mkdir()
    for v in range(1, segments + 1):
        nib.save(nib.Nifti1Image((labels == v).astype(np.uint8), AFFINE),
                 str(paths["masks"] / f"structure_{v:03d}.nii.gz"))
    return paths


# ---- one measurement (runs in its own process) ----------------------------------------------
def _op(kind: str, path: Path, out_dir: Path):
    """The operation to time; its libraries are imported here, outside the timing."""
    if kind.startswith("tagcast"):
        import nibabel  # noqa: F401
        import nrrd  # noqa: F401
        import scipy.ndimage  # noqa: F401

        import tagcast.io.mask_folder  # noqa: F401
        import tagcast.io.metaimage  # noqa: F401
        import tagcast.io.seg_nrrd  # noqa: F401
        import tagcast.model.lut_presets  # noqa: F401
    if kind == "tagcast-read":  # the format reader alone, like SimpleITK's (no canonicalisation)
        from tagcast.io import metaimage
        return lambda: metaimage.read(path)
    if kind == "sitk-read":
        import SimpleITK as sitk
        return lambda: sitk.GetArrayFromImage(sitk.ReadImage(str(path)))
    if kind == "tagcast-write-mha":
        from tagcast.io import load_volume, write_volume
        vol = load_volume(path)
        return lambda: write_volume(vol, out_dir / "w.mha", force=True)
    if kind == "sitk-write-mha":
        import SimpleITK as sitk
        img = sitk.ReadImage(str(path))
        return lambda: sitk.WriteImage(img, str(out_dir / "s.mha"), useCompression=True)
    if kind == "tagcast-labels":
        from tagcast.io import load_labels
        return lambda: load_labels(path)
    if kind == "slicerio-read":
        import slicerio
        return lambda: slicerio.read_segmentation(str(path))
    if kind == "tagcast-write-seg":
        from tagcast.io import load_labels, write_labels
        labels = load_labels(path)
        return lambda: write_labels(labels, out_dir / "w.seg.nrrd", force=True)
    if kind == "tagcast-write-nrrd":
        from tagcast.io import load_labels, write_labels
        labels = load_labels(path)
        return lambda: write_labels(labels, out_dir / "w.nrrd", force=True)
    raise SystemExit(f"unknown measurement {kind}")


def _status_kb(field: str) -> int:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    return 0


def measure_one(kind: str, path: Path, out_dir: Path) -> dict:
    """Wall and CPU seconds of one operation, and how far its peak RSS rose above the start."""
    fn = _op(kind, path, out_dir)
    fn()  # warm-up: lazy imports, JIT and the page cache count for neither side
    try:  # reset the peak-RSS mark (Linux): the imports' peak must not hide the operation's
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
    except OSError:
        pass
    rss0 = _status_kb("VmRSS")
    w0, c0 = time.perf_counter(), time.process_time()
    result = fn()
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    peak = _status_kb("VmHWM") or resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    del result
    return {"wall_s": wall, "cpu_s": cpu, "rss_growth_mb": max(peak - rss0, 0) / 1024}


def run_child(kind: str, path: Path, out_dir: Path) -> dict | None:
    proc = subprocess.run([sys.executable, __file__, "--one", kind, str(path), str(out_dir)],
                          capture_output=True, text=True, cwd=REPO, timeout=600)
    if proc.returncode != 0:
        if "No module named 'SimpleITK'" in proc.stderr:
            return None
        raise SystemExit(f"{kind} failed:\n{proc.stderr[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


# ---- the table -------------------------------------------------------------------------------
ROWS = [  # (what, ours, reference, input key)
    ("MetaImage read, zlib", "tagcast-read", "sitk-read", "ct_gz"),
    ("MetaImage read, raw", "tagcast-read", "sitk-read", "ct_raw"),
    ("MetaImage write, zlib", "tagcast-write-mha", "sitk-write-mha", "ct_gz"),
    (".seg.nrrd read (vs slicerio)", "tagcast-labels", "slicerio-read", "seg"),
    (".seg.nrrd read (vs plain .nrrd)", "tagcast-labels", "tagcast-labels:nrrd", "seg"),
    (".seg.nrrd write (vs plain .nrrd)", "tagcast-write-seg", "tagcast-write-nrrd", "seg"),
    ("mask folder read (vs one NIfTI)", "tagcast-labels", "tagcast-labels:nifti", "masks"),
]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="48³, 6 segments")
    ap.add_argument("--size", type=int, default=None)
    ap.add_argument("--segments", type=int, default=None)
    ap.add_argument("--json", default=None, help="also write the figures here")
    ap.add_argument("--one", nargs=3, metavar=("KIND", "PATH", "OUT"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(measure_one(args.one[0], Path(args.one[1]), Path(args.one[2]))))
        return 0
    n = args.size or (48 if args.quick else 256)
    segments = args.segments or (6 if args.quick else 20)
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        paths = make_inputs(tmp, n, segments)
        print(f"inputs: {n}³ int16 CT-like volume, {n}³ uint8 labels with {segments} segments\n")
        print("| what | tagcast wall s | CPU s | RSS +MB | reference | ref wall s | CPU s | RSS +MB | CPU ratio |")
        print("|---|---|---|---|---|---|---|---|---|")
        for what, ours, ref, key in ROWS:
            mine = run_child(ours, paths[key], tmp)
            ref_kind, _, ref_key = ref.partition(":")
            theirs = run_child(ref_kind, paths[ref_key or key], tmp)
            ref_name = {"sitk-read": "SimpleITK", "sitk-write-mha": "SimpleITK",
                        "slicerio-read": "slicerio"}.get(ref_kind, f"tagcast {ref_key or 'plain'}")
            row = {"what": what, "tagcast": mine, "reference": ref_name, "ref": theirs}
            results.append(row)
            if theirs is None:
                print(f"| {what} | {mine['wall_s']:.3f} | {mine['cpu_s']:.3f} | "
                      f"{mine['rss_growth_mb']:.0f} | {ref_name} not installed | – | – | – | – |")
                continue
            ratio = mine["cpu_s"] / max(theirs["cpu_s"], 1e-9)
            print(f"| {what} | {mine['wall_s']:.3f} | {mine['cpu_s']:.3f} | {mine['rss_growth_mb']:.0f} "
                  f"| {ref_name} | {theirs['wall_s']:.3f} | {theirs['cpu_s']:.3f} | "
                  f"{theirs['rss_growth_mb']:.0f} | {ratio:.2f} |")
    if args.json:
        Path(args.json).write_text(json.dumps({"size": n, "segments": segments, "rows": results},
                                              indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
