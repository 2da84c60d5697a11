"""The dask engine's split phase alone (epsilon split + neck split, chunked) next to the
in-memory ``epsilon_split`` + ``split_necks`` on the same voted labels, same run.

The chunked pipeline runs once in this process up to the split phase (the phases before it are
``dask_bench``'s business); its voted label store is kept and the split phase
(``chunked.components.split`` + ``chunked.necks.split``, then the object pass) is timed on it
``--repeat`` times, with the block tasks synchronous in this process and on a 1-worker
``distributed.LocalCluster`` (one thread, ``NUMBA_NUM_THREADS=1``).  Printed: wall and CPU s
(the client's; the worker's from ``client.run``), and whether the labels equal the in-memory
split's exactly.  The in-memory split runs on one numba thread too (what a worker has).

    python3 -m benchmarks.dask_split_bench            # 256³ phantom (dask_bench's), 128³ chunks
    python3 -m benchmarks.dask_split_bench --ct       # example_ct zoomed ×2 (244×202×224, 1.5 mm)
    python3 -m benchmarks.dask_split_bench --quick    # 64³, 32³ chunks (a smoke run)
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


def _volume(args):
    if args.ct:
        import nibabel as nib
        from scipy import ndimage as ndi


        path = Path(args.data) / "example_ct.nii.gz"
        if not path.exists():
            raise SystemExit(f"dask_split_bench: {path} not found (--data DIR holds the "
                             "TotalSegmentator example scans); skipped")
        img = np.asarray(nib.load(path).dataobj).astype(np.float32)
        return ndi.zoom(img, 2, order=1).astype(np.float32), (1.5, 1.5, 1.5), "example_ct ×2"
    from benchmarks.phantoms import make_phantom

    n = 64 if args.quick else 256
    img, _ = make_phantom(n, setting="medium", supersample=1, seed=0)
    return img.astype(np.float32), (1.0, 1.0, 1.0), f"{n}³ phantom"


class _Ph:
    cancel = None

    def tick(self, fraction):
        pass


def capture(img, spacing, chunks, scratch: Path) -> dict:
    """Run the chunked pipeline in this process up to the split; keep its voted store."""
    import dask.array as da

    from tagcast.segmentation import SegmentParams
    from tagcast.segmentation.chunked import components, engine

    state = {}
    orig = components.split

    def keep(voted, local_store, id_of, id_counts, spacing, params, report, ph, **kw):
        shutil.copytree(voted.path, scratch / "voted-kept.zarr")
        state.update(grid=voted.grid, id_of=id_of, id_counts=id_counts, spacing=spacing,
                     params=params)
        return orig(voted, local_store, id_of, id_counts, spacing, params, report, ph, **kw)

    components.split = keep
    try:
        engine.segment_chunked(da.from_array(img, chunks=(chunks,) * 3), k=5,
                               params=SegmentParams(), spacing=spacing,
                               scratch=scratch / "pipeline")
    finally:
        components.split = orig
    shutil.rmtree(scratch / "pipeline", ignore_errors=True)
    return state


def memory_split(state, scratch):
    """The in-memory split on the kept labels: (labels, wall s, CPU s)."""
    from tagcast.segmentation.chunked._blocks import Store
    from tagcast.segmentation.necks import split_necks
    from tagcast.segmentation.split import epsilon_split

    p, grid = state["params"], state["grid"]
    voted = Store(scratch / "voted-kept.zarr", grid, np.uint8, create=False)
    ids = state["id_of"][voted.read(tuple(slice(0, n) for n in grid.shape))]
    t0, c0 = time.perf_counter(), time.process_time()
    eps, _, _ = epsilon_split(ids, epsilon_mm=p.epsilon_mm, spacing=state["spacing"],
                              min_fraction=p.split_min_fraction, min_voxels=p.split_min_voxels,
                              radius_fraction=p.split_radius_fraction)
    lab, _, _ = split_necks(eps, spacing=state["spacing"], depth_mm=p.neck_depth_mm,
                            min_voxels=p.split_min_voxels)
    return lab, time.perf_counter() - t0, time.process_time() - c0


def chunked_split(state, img, scratch, run_dir, budget):
    """The chunked split phase and the object pass on ``img`` (a dask array over a store):
    (labels, split wall s, client CPU s, objects wall s, neck stats)."""
    from tagcast.segmentation.chunked import components
    from tagcast.segmentation.chunked import necks as chunked_necks
    from tagcast.segmentation.chunked._blocks import Store
    from tagcast.segmentation.pipeline import SegmentReport

    grid, p, sp = state["grid"], state["params"], state["spacing"]
    shutil.rmtree(run_dir, ignore_errors=True)
    run_dir.mkdir(parents=True)
    voted = Store(scratch / "voted-kept.zarr", grid, np.uint8, create=False)
    report = SegmentReport()
    t0, c0 = time.perf_counter(), time.process_time()
    local = Store(run_dir / "components.zarr", grid, np.int32)
    moves, parent, n_split, comps = components.split(voted, local, state["id_of"],
                                                     state["id_counts"], sp, p, report, _Ph())
    cuts, source, n_ids = chunked_necks.split(local, comps, comps.ids(), n_split, run_dir, sp,
                                              p, report, _Ph(), budget_bytes=budget)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    t1 = time.perf_counter()
    out = Store(run_dir / "labels.zarr", grid, np.uint8 if n_ids <= 256 else np.uint16)
    cluster_of = [0] * n_ids  # not looked at here
    components.final_labels(voted, local, out, img, state["id_of"], moves, n_ids, cluster_of,
                            sp, _Ph(), necks=cuts)
    t_obj = time.perf_counter() - t1
    lab = out.read(tuple(slice(0, n) for n in grid.shape))
    return lab, wall, cpu, t_obj, cuts.stats


def _worker_cpu():
    return time.process_time()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ct", action="store_true", help="example_ct zoomed ×2 instead")
    ap.add_argument("--data", default="/work/shared/data/totalseg",
                    help="folder of the TotalSegmentator example scans (--ct)")
    ap.add_argument("--quick", action="store_true", help="64³ phantom")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--chunks", type=int, default=None, help="block edge (128; --quick 32)")
    ap.add_argument("--budget", type=int, default=1 << 30,
                    help="the neck split's task budget in bytes (default 1 GiB)")
    ap.add_argument("--no-cluster", action="store_true", help="in this process only")
    args = ap.parse_args(argv)
    from tagcast.segmentation.chunked._blocks import Store, from_zarr

    img, spacing, what = _volume(args)
    args.chunks = args.chunks or (32 if args.quick else 128)
    with tempfile.TemporaryDirectory(prefix="dask_split_bench-") as tmp:
        scratch = Path(tmp)
        state = capture(img, spacing, args.chunks, scratch)
        raw = Store(scratch / "image.zarr", state["grid"], np.float32)
        raw.write(tuple(slice(0, n) for n in img.shape), img)
        img = from_zarr(raw.path)  # the workers read it, as the engine's image
        print(f"dask_split_bench: {what}, chunks {args.chunks}³, {os.cpu_count()} cores, "
              f"load {os.getloadavg()[0]:.1f}")
        ref, mw, mc = memory_split(state, scratch)
        mem = [(mw, mc)] + [memory_split(state, scratch)[1:] for _ in range(args.repeat - 1)]
        print("in memory (epsilon_split + split_necks)   " + "  ".join(
            f"wall {w:5.2f} s CPU {c:5.2f} s" for w, c in mem))
        for r in range(args.repeat):
            lab, w, c, t_obj, stats = chunked_split(state, img, scratch, scratch / "run", args.budget)
            print(f"chunked, in this process           run {r + 1}: split wall {w:5.2f} s CPU "
                  f"{c:5.2f} s; objects {t_obj:4.2f} s; labels identical: "
                  f"{np.array_equal(lab, ref)}")
        print(f"    neck split: {stats}")
        if not args.no_cluster:
            from distributed import Client, LocalCluster

            with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                              dashboard_address="127.0.0.1:0") as cluster, \
                    Client(cluster) as client:
                for r in range(args.repeat):
                    w0 = list(client.run(_worker_cpu).values())[0]
                    lab, w, c, t_obj, _ = chunked_split(state, img, scratch, scratch / "run",
                                                        args.budget)
                    w1 = list(client.run(_worker_cpu).values())[0]
                    print(f"chunked, 1-worker LocalCluster     run {r + 1}: split wall {w:5.2f} s "
                          f"(+ objects {t_obj:4.2f} s); worker CPU {w1 - w0:5.2f} s (split + "
                          f"objects); labels identical: {np.array_equal(lab, ref)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
