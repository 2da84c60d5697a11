"""Out-of-core segmentation on dask next to the in-memory pipeline, same run.

Each case runs in a fresh subprocess (so its peak RSS is its own):

Both engines run the default parameters (the modality's: the phantoms are "mr", so the Potts
field, the inner background, the epsilon split and the neck split run).

* ``memory``: ``segmentation.segment`` on the whole volume (read from the same OME-Zarr);
* ``memory, one thread``: the same with ``NUMBA_NUM_THREADS=1`` (what a one-thread worker has);
* ``dask``: ``tagcast segment --engine dask``'s path (``tagcast.dask_engine``) on a
  ``distributed.LocalCluster`` of 1 worker process with 1 or 2 task threads, and of 2 workers
  with 1 thread each, the input read by the workers from the OME-Zarr, the output written as
  an OME-Zarr label image.

Every case first makes one untimed 64³ run in its own process (on its own cluster), so numba's
kernels are loaded — or compiled, when a source file changed since the cache was written — and
the imports done before the clock starts; then ``--repeat`` timed runs (default 3), of which
the median (by wall time) is printed, every run's wall time beside it.  The workers' CPU is
that run's alone.  The dask rows give their ratio to both in-memory rows, and the segmentation
alone (without writing the OME-Zarr output, which the in-memory rows do not do) to memory.

Printed per case: wall and CPU seconds (the client's, and the workers' summed), the cluster's
start-up apart, peak RSS of the client and of each worker, bytes the workers spilled to disk,
whether a worker was killed (a worker's address changed), and the agreement of the labels with
the in-memory ones (identical fraction, adjusted Rand index).  The ratios are the targets:
dask local at 256³ ≤ 2.5× the in-memory wall time; with ``--big`` a generated OME-Zarr of
≥ 1 GiB (float64 580³, 1.56 GB) on 2 workers of 1.5 GB each (below the volume's size) keeps the client under
1 GB with no worker killed, and the 1 → 2 worker scaling.

    python3 -m benchmarks.dask_bench             # 256³: memory, dask 1×1, 1×2, 2×1
    python3 -m benchmarks.dask_bench --repeat 1 --shapes 1x2   # one shape, one timed run
    python3 -m benchmarks.dask_bench --big       # + the ≥ 1 GiB volume (minutes)
    python3 -m benchmarks.dask_bench --quick     # 64³ (the test suite's smoke run)
    python3 -m benchmarks.dask_bench --input nifti --shapes 1x2 --before-commit C  # A/B vs C
    python3 -m benchmarks.dask_bench --potts-rounds 5 --before-commit C   # Potts CPU A/B

``--input nifti`` reads the phantom from an uncompressed NIfTI (a non-zarr input, staged into
scratch); every dask row says how many bytes the client and workers wrote to disk (scratch
stores and output: ``/proc/self/io``).  ``--before-commit C`` runs the dask shapes with C's
tagcast too (a git archive on ``PYTHONPATH``), taking turns, and prints this tree ÷ before
(CPU, peak RSS, wall, bytes written); with ``--potts-rounds N`` only the Potts phase in
process, N rounds.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from benchmarks._metrics import adjusted_rand_index, peak_rss  # noqa: E402

K = 5


def bench_params():
    """The parameters both engines run: the defaults (resolved per modality by each)."""
    from tagcast.segmentation import SegmentParams

    return SegmentParams()
BIG_EDGE = 580  # float64 580³ = 1.56 GB: ≥ 1 GiB and above a worker's 1.5 GB
WARM_EDGE, WARM_CHUNKS = 64, 32  # every case's untimed warm-up run
#: the LocalCluster shapes at 256³: (workers, threads per worker)
SHAPES = ((1, 1), (1, 2), (2, 1))


# ------------------------------------------------------------------------- inputs
def write_phantom_zarr(path: Path, n: int, chunks: int = 128) -> None:
    """The segment_bench phantom (``make_phantom(n, supersample=1)``) as an OME-Zarr image."""
    from benchmarks.phantoms import make_phantom
    from tagcast.io.zarr_io import write_ome_zarr
    from tagcast.model.volume import Volume

    img, _ = make_phantom(n, setting="medium", supersample=1, seed=0)
    vol = Volume(data=img, spacing=(1.0, 1.0, 1.0), affine=np.eye(4), source_orientation="RAS")
    write_ome_zarr(path, vol, chunks=chunks, n_levels=1)


def _big_block(block_id, edge, chunks):
    """One chunk of the generated big volume: balls of 5 classes on a jittered lattice, a
    smooth shading and noise (seeded by the chunk: the same volume on every run)."""
    lo = [b * c for b, c in zip(block_id, chunks)]
    hi = [min(a + c, edge) for a, c in zip(lo, chunks)]
    x, y, z = np.meshgrid(*[np.arange(a, b, dtype=np.float32) for a, b in zip(lo, hi)],
                          indexing="ij", sparse=True)
    period, radius = 48.0, 17.0
    cx, cy, cz = (np.floor(v / period) for v in (x, y, z))
    cls = ((cx * 7 + cy * 13 + cz * 5) % 4 + 1).astype(np.int32)
    d2 = ((x - (cx + 0.5) * period) ** 2 + (y - (cy + 0.5) * period) ** 2
          + (z - (cz + 0.5) * period) ** 2)
    means = np.array([100.0, 250.0, 400.0, 550.0, 700.0], np.float32)
    img = np.where(d2 < radius ** 2, means[cls], means[0]).astype(np.float32)
    img *= np.float32(1.0) + np.float32(0.1) * (x / edge)
    rng = np.random.default_rng(abs(hash(tuple(block_id))) % 2**32)
    img += rng.normal(0.0, 30.0, img.shape).astype(np.float32)
    return img.astype(np.float64)


def write_big_zarr(path: Path, edge: int = BIG_EDGE, chunks: int = 128) -> None:
    """A float64 OME-Zarr of ``edge``³ voxels written chunk by chunk (never whole in RAM);
    float64 gives the most bytes for the voxels, so the case fits a 2-core machine's hour."""
    import dask
    import dask.array as da
    import zarr
    from ome_zarr.writer import write_multiscale

    arr = da.map_blocks(lambda block_info=None: _big_block(
        block_info[None]["chunk-location"], edge, (chunks,) * 3),
        chunks=((chunks,) * (edge // chunks) + ((edge % chunks,) if edge % chunks else ()),) * 3,
        dtype=np.float64)
    group = zarr.open_group(str(path), mode="w-")
    axes = [{"name": n, "type": "space", "unit": "millimeter"} for n in "zyx"]
    with dask.config.set(scheduler="threads", num_workers=2):
        write_multiscale([arr], group, axes=axes, storage_options={"chunks": (chunks,) * 3},
                         coordinate_transformations=[[{"type": "scale", "scale": [1.0] * 3}]])


def write_phantom_nifti(path: Path, n: int) -> None:
    """The same phantom as an uncompressed NIfTI (memory-mapped when read): a non-zarr input,
    which the engine stages into its scratch folder for the workers."""
    import nibabel as nib
    from benchmarks.phantoms import make_phantom

    img, _ = make_phantom(n, setting="medium", supersample=1, seed=0)
    nib.save(nib.Nifti1Image(img, np.eye(4)), str(path))


# ------------------------------------------------------------------------- cases
def _warm_memory() -> None:
    """One small in-memory run first, so the timed runs compare warm engines (numba's kernels
    loaded or compiled, the imports done) — what a second run in the same process sees."""
    from benchmarks.phantoms import make_phantom
    from tagcast.segmentation import segment

    img, _ = make_phantom(WARM_EDGE, setting="medium", supersample=1, seed=0)
    segment(img, k=K, spacing=(1.0, 1.0, 1.0), params=bench_params())


def _case_memory(spec) -> dict:
    from tagcast.io.chunked import open_chunked
    from tagcast.segmentation import segment

    with tempfile.TemporaryDirectory() as tmp:
        vol = open_chunked(spec["input"], chunks=(128,) * 3, scratch=Path(tmp))
        with __import__("dask").config.set(scheduler="threads"):
            img = vol.data.compute()
    _warm_memory()
    runs = []
    for _ in _turns(spec):
        t0, c0 = time.perf_counter(), time.process_time()
        res = segment(img, k=K, spacing=vol.spacing, params=bench_params())
        runs.append(_said(spec, {"wall_s": time.perf_counter() - t0,
                                 "client_cpu_s": time.process_time() - c0,
                                 "phases": res.report.phase_seconds}))
    np.save(spec["labels"], res.labels)
    return dict(_median_run(runs), client_peak_rss=peak_rss(), objects=len(res.objects))


def _turns(spec):
    """The timed runs of a case: ``spec["repeat"]`` of them; interleaved (``run_interleaved``),
    each waits for the parent's "go" on stdin after saying "@@ready", so only one case of the
    bench runs at a time and the cases take turns under the same load."""
    for i in range(spec.get("repeat", 1)):
        if spec.get("interleave"):
            print("@@ready", flush=True)
            if sys.stdin.readline().strip() != "go":
                raise SystemExit("dask_bench: the parent went away")
        yield i


def _said(spec, run: dict) -> dict:
    if spec.get("interleave"):
        print("@@run " + json.dumps(run), flush=True)
    return run


def _median_run(runs: list) -> dict:
    """The run of median wall time (the lower middle one of an even count), with every run's
    wall seconds beside it (``walls``)."""
    order = sorted(range(len(runs)), key=lambda i: runs[i]["wall_s"])
    out = dict(runs[order[(len(runs) - 1) // 2]], walls=[r["wall_s"] for r in runs])
    if "segment_wall_s" in runs[0]:
        out["segment_walls"] = [r["segment_wall_s"] for r in runs]
    return out


def _worker_stats(dask_worker=None):
    import resource

    spilled = getattr(getattr(dask_worker, "data", None), "spilled_total", None)
    return {"peak_rss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
            "cpu_s": time.process_time(), "write_bytes": written_bytes(),
            "spilled_bytes": int(getattr(spilled, "disk", 0) or 0) if spilled is not None else 0}


def written_bytes() -> int:
    """Bytes this process has sent to storage (``/proc/self/io`` ``write_bytes``, counted
    when a page is dirtied, less what was cancelled by deleting or truncating it before the
    write-back: what a run wrote to its scratch stores and output)."""
    try:
        with open("/proc/self/io") as f:
            io = dict(line.split(": ") for line in f.read().splitlines())
    except OSError:
        return 0
    return int(io.get("write_bytes", 0))


def _dask_run(client, spec, src, chunks, out, scratch) -> tuple:
    """One segmentation through the engine (read, segment, write the OME-Zarr); returns
    ``(result, measurements)`` with the workers' CPU of this run alone."""
    from tagcast.dask_engine import run_chunked, write_outputs
    from tagcast.io.chunked import open_chunked

    before = client.run(_worker_stats)
    cpu0 = {a: w["cpu_s"] for a, w in before.items()}
    w0 = written_bytes() + sum(w["write_bytes"] for w in before.values())
    c0, t1 = time.process_time(), time.perf_counter()
    vol = open_chunked(src, chunks=(chunks,) * 3, scratch=scratch)
    res = run_chunked(vol, k=K, params=bench_params(), chunks=None, scratch=scratch)
    t_seg = time.perf_counter() - t1
    write_outputs(res, out, str(out), kind="ome-zarr", volume=vol, force=True)
    wall, cpu = time.perf_counter() - t1, time.process_time() - c0
    after = client.run(_worker_stats)
    cpus = {a: w["cpu_s"] - cpu0.get(a, 0.0) for a, w in after.items()}
    wrote = written_bytes() + sum(w["write_bytes"] for w in after.values()) - w0
    return res, {"wall_s": wall, "segment_wall_s": t_seg, "client_cpu_s": cpu,
                 "worker_cpu_s": list(cpus.values()), "phases": res.report.phase_seconds,
                 "written_bytes": wrote, "input_staged": bool(vol.staged)}


def _case_dask(spec) -> dict:
    from tagcast.dask_engine import ClusterOptions, dask_client, describe

    out = Path(spec["output"])
    scratch = out.with_name(out.name + ".scratch")
    t0 = time.perf_counter()
    opts = ClusterOptions(workers=spec["workers"], memory_limit=spec.get("memory_limit"),
                          threads_per_worker=spec.get("threads"))
    with dask_client(opts) as client:
        t_up = time.perf_counter() - t0
        threads = [w["threads"] for w in describe(client, opts)["workers"]]
        before = set(client.scheduler_info()["workers"])
        if spec.get("warmup"):  # the same small run first: every worker's kernels loaded
            warm = out.with_name(out.name + ".warm.ome.zarr")
            _dask_run(client, spec, spec["warmup"], WARM_CHUNKS, warm, scratch)
            shutil.rmtree(warm, ignore_errors=True)
            shutil.rmtree(scratch, ignore_errors=True)
        runs = []
        for _ in _turns(spec):
            res, run = _dask_run(client, spec, spec["input"], spec["chunks"], out, scratch)
            runs.append(_said(spec, run))
        stats = client.run(_worker_stats)
        after = set(client.scheduler_info()["workers"])
        if spec.get("labels"):
            np.save(spec["labels"], res.labels.read(tuple(slice(0, n) for n in
                                                          res.labels.grid.shape)))
    shutil.rmtree(scratch, ignore_errors=True)
    best = _median_run(runs)
    workers = [dict(w, cpu_s=c) for w, c in zip(stats.values(), best["worker_cpu_s"])]
    return dict(best, startup_s=t_up, client_peak_rss=peak_rss(), workers=workers,
                threads=threads, workers_killed=len(before - after),
                objects=len(res.objects), tasks=res.engine["tasks"],
                blocks=res.engine["blocks"], neck_split=res.engine.get("neck_split"),
                warnings=list(res.report.warnings))


def _case_potts(spec) -> dict:
    """The chunked pipeline in this process (block tasks synchronous; run with one numba
    thread) on the bench phantom: process CPU of the Potts phase (``chunked.labels.potts``)
    and of the whole run, peak RSS, an md5 of the labels."""
    import hashlib
    import resource

    import dask.array as da
    from benchmarks.phantoms import make_phantom
    from tagcast.segmentation.chunked import engine, segment_chunked

    img, _ = make_phantom(spec["size"], setting="medium", supersample=1, seed=0)
    with tempfile.TemporaryDirectory() as tmp:
        segment_chunked(da.from_array(img[:64, :64, :64].copy(), chunks=32), k=K,
                        params=bench_params(), scratch=Path(tmp) / "warm")
        spent, potts = {}, engine.lab.potts

        def timed(*args, **kwargs):
            c = time.process_time()
            out = potts(*args, **kwargs)
            spent["potts"] = time.process_time() - c
            return out

        engine.lab.potts = timed
        c0 = time.process_time()
        res = segment_chunked(da.from_array(img, chunks=spec["chunks"]), k=K,
                              params=bench_params(), scratch=Path(tmp) / "run")
        total = time.process_time() - c0
        labels = res.labels.read(tuple(slice(0, n) for n in res.labels.grid.shape))
    return {"potts_cpu_s": spent.get("potts", 0.0), "total_cpu_s": total,
            "peak_rss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
            "labels_md5": hashlib.md5(labels.tobytes()).hexdigest(),
            "vote_changes": list(res.report.vote_changes)}


def potts_ab(size: int, chunks: int, rounds: int, before_env: dict) -> None:
    """``--potts-rounds``: the Potts phase's CPU, this tree against the before tree, each run
    in its own process (one numba thread), alternating which goes first.  The before tree is
    a fresh export: its first run compiles its kernels in the warm-up (untimed, but its peak
    RSS includes the compile)."""
    rows = {"this tree": [], "before": []}
    one = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    for r in range(rounds):
        order = ["this tree", "before"] if r % 2 == 0 else ["before", "this tree"]
        for name in order:
            env = dict(one, **(before_env if name == "before" else {}))
            rows[name].append(run_case({"name": f"potts {name}", "kind": "potts", "size": size,
                                        "chunks": chunks, "env": env}))
        a, b = rows["this tree"][-1], rows["before"][-1]
        print(f"potts round {r + 1}: Potts CPU {a['potts_cpu_s']:.2f} s / before "
              f"{b['potts_cpu_s']:.2f} s = ×{a['potts_cpu_s'] / b['potts_cpu_s']:.2f}; whole run "
              f"{a['total_cpu_s']:.2f} / {b['total_cpu_s']:.2f} CPU s; peak RSS "
              f"{_mb(a['peak_rss'])} / {_mb(b['peak_rss'])}; labels "
              f"{'identical' if a['labels_md5'] == b['labels_md5'] else 'DIFFER'}", flush=True)

    def med(name, key):
        v = sorted(x[key] for x in rows[name])
        return v[(len(v) - 1) // 2]

    print(f"potts medians: Potts CPU {med('this tree', 'potts_cpu_s'):.2f} / "
          f"{med('before', 'potts_cpu_s'):.2f} s, whole run {med('this tree', 'total_cpu_s'):.2f}"
          f" / {med('before', 'total_cpu_s'):.2f} CPU s")


def run_case(spec: dict) -> dict:
    """Run one case in a fresh interpreter; returns its measurements."""
    proc = subprocess.run([sys.executable, "-m", "benchmarks.dask_bench", "--case",
                           json.dumps(spec)], cwd=REPO, capture_output=True, text=True,
                          env={**os.environ, **spec.get("env", {})})
    if proc.returncode != 0:
        raise RuntimeError(f"case {spec['name']} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def run_interleaved(specs: list, repeat: int) -> dict:
    """Run the cases side by side, each in its own interpreter (its peak RSS its own), taking
    turns: every case warms up, then round after round each case makes one timed run while the
    others wait (the order rotates each round).  On a shared, noisy machine a case's runs then
    meet the same load as the others' runs of that round, which makes the per-round ratios
    (:func:`round_ratio`) fair.  Returns ``{name: result}``, each result with its ``runs``."""
    procs = {}
    for spec in specs:
        err = tempfile.TemporaryFile(mode="w+")
        proc = subprocess.Popen(
            [sys.executable, "-m", "benchmarks.dask_bench", "--case",
             json.dumps(dict(spec, interleave=True, repeat=repeat))],
            cwd=REPO, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=err, text=True,
            env={**os.environ, **spec.get("env", {})})
        procs[spec["name"]] = (proc, err)

    def expect(name, tag):
        proc, err = procs[name]
        for line in proc.stdout:
            if line.startswith(tag):
                return line[len(tag):].strip()
        proc.wait()
        err.seek(0)
        raise RuntimeError(f"case {name} failed:\n{err.read()[-3000:]}")

    names = list(procs)
    try:
        for name in names:
            expect(name, "@@ready")  # every warm-up done before the first timed run
        for r in range(repeat):
            for name in names[r % len(names):] + names[:r % len(names)]:
                if r > 0:
                    expect(name, "@@ready")
                procs[name][0].stdin.write("go\n")
                procs[name][0].stdin.flush()
                expect(name, "@@run")
        results = {}
        for name in names:
            proc, err = procs[name]
            proc.stdin.close()
            out = proc.stdout.read()  # (communicate() would miss what the reads above buffered)
            proc.wait()
            if proc.returncode != 0:
                err.seek(0)
                raise RuntimeError(f"case {name} failed:\n{err.read()[-3000:]}")
            results[name] = json.loads(out.strip().splitlines()[-1])
        return results
    finally:
        for proc, err in procs.values():
            if proc.poll() is None:
                proc.kill()
            err.close()


def round_ratio(r, ref, key="walls") -> float:
    """The median over rounds of ``wall(r) / wall(ref)`` in the same round (``key``:
    ``segment_walls`` for the segmentation alone, without the output write)."""
    ratios = sorted(a / b for a, b in zip(r[key], ref["walls"]))
    return ratios[(len(ratios) - 1) // 2] if len(ratios) % 2 else \
        0.5 * (ratios[len(ratios) // 2 - 1] + ratios[len(ratios) // 2])


# ------------------------------------------------------------------------- report
def _mb(n) -> str:
    return f"{n / 1e6:7.0f} MB"


def _row(name, r, ref=None, ref1=None) -> str:
    s = f"{name:<32s} wall {r['wall_s']:7.2f} s"
    if "segment_wall_s" in r:
        s += f" (segment {r['segment_wall_s']:6.2f} s, cluster start {r['startup_s']:4.1f} s)"
    s += f"  client CPU {r['client_cpu_s']:6.2f} s  client RSS {_mb(r['client_peak_rss'])}"
    if ref is not None:
        s += f"  ×{round_ratio(r, ref):.2f} of memory"
    if ref1 is not None:
        s += f", ×{round_ratio(r, ref1):.2f} of one thread"
    if ref is not None and "segment_walls" in r:  # memory's rows write no output
        s += f" (segment alone ×{round_ratio(r, ref, 'segment_walls'):.2f} of memory)"
    if len(r.get("walls", ())) > 1:
        s += "\n    runs (wall s, round by round): " + ", ".join(f"{w:.2f}" for w in r["walls"]) \
            + " (the median run shown; ratios: median of the rounds' ratios)"
    return s


def _phases(r) -> str:
    return "\n    phases (wall s): " + ", ".join(f"{k} {v:.1f}" for k, v in r["phases"].items()
                                                 if v >= 0.05)


def _workers(r) -> str:
    if "workers" not in r:
        return ""
    phases = ", ".join(f"{k} {v:.1f}" for k, v in r["phases"].items() if v >= 0.05)
    threads = r.get("threads") or [None] * len(r["workers"])
    parts = [f"worker {i}{f' ({t} thread' + 's' * (t > 1) + ')' if t else ''}: peak RSS {_mb(w['peak_rss'])}, CPU "
             f"{w['cpu_s']:6.1f} s, spilled {_mb(w['spilled_bytes'])}"
             for i, (w, t) in enumerate(zip(r["workers"], threads))]
    text = "    " + "; ".join(parts) + f"; killed {r['workers_killed']}; {r['tasks']} tasks, " \
        f"{r['blocks']} blocks; total CPU {_cpu(r):.1f} s\n    phases (wall s): {phases}"
    if "written_bytes" in r:
        text += (f"\n    written to disk (client + workers: scratch stores, output): "
                 f"{_mb(r['written_bytes'])}{' (input staged)' if r.get('input_staged') else ''}")
    necks = r.get("neck_split")
    if necks:
        text += (f"\n    neck split: {necks['block_tasks']} block tasks "
                 f"({necks.get('in_block_components', '?')} components), "
                 f"{necks['spanning_tasks']} spanning-component tasks, largest box "
                 f"{necks['largest_box_voxels']} voxels (~{_mb(necks['largest_box_bytes'])} "
                 f"held), left whole {necks['left_whole']}")
    for w in r.get("warnings") or []:
        text += f"\n    warning: {w}"
    return text


def _ab(a, b) -> str:
    """This tree ÷ the before tree, same run: CPU (client + workers), the largest peak RSS
    (client or a worker), bytes written, wall (median of the rounds' ratios)."""
    rss = lambda r: max([r["client_peak_rss"]] + [w["peak_rss"] for w in r["workers"]])  # noqa: E731
    text = (f"    this tree ÷ before: CPU {_cpu(a) / _cpu(b):.2f}, peak RSS (largest process) "
            f"{rss(a) / rss(b):.2f}, wall {round_ratio(a, b):.2f}")
    if a.get("written_bytes") and b.get("written_bytes"):
        text += f", bytes written {a['written_bytes'] / b['written_bytes']:.2f}"
    return text


def _cpu(r) -> float:
    """Client + workers' CPU seconds."""
    return r["client_cpu_s"] + sum(w["cpu_s"] for w in r.get("workers", []))


def _agreement(a_path, b_path) -> str:
    a, b = np.load(a_path), np.load(b_path)
    return (f"    labels vs memory: identical {np.mean(a == b) * 100:.4f} %, ARI "
            f"{adjusted_rand_index(a, b):.5f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="64³ only")
    ap.add_argument("--big", action="store_true", help="also the ≥ 1 GiB OME-Zarr case")
    ap.add_argument("--big-once", action="store_true", help="the big case on 2 workers only")
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--repeat", type=int, default=3,
                    help="timed runs per case after its warm-up (the median is shown)")
    ap.add_argument("--shapes", nargs="*", metavar="WxT",
                    help="only these LocalCluster shapes (workers x threads), e.g. 1x2 2x1")
    ap.add_argument("--input", choices=("ome-zarr", "nifti"), default="ome-zarr",
                    help="the 256³ input's format (nifti: a non-zarr input, staged)")
    ap.add_argument("--before-commit", metavar="COMMIT",
                    help="also run the dask shapes with COMMIT's tagcast (a git archive on "
                         "PYTHONPATH), interleaved: a same-run A/B")
    ap.add_argument("--potts-rounds", type=int, default=0, metavar="N",
                    help="with --before-commit: only the Potts phase's CPU A/B, in process "
                         "(N rounds), not the cluster cases")
    ap.add_argument("--case", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.case:
        spec = json.loads(args.case)
        result = {"memory": _case_memory, "potts": _case_potts}.get(spec["kind"],
                                                                     _case_dask)(spec)
        print(json.dumps(result))
        return 0
    n = 64 if args.quick else args.size
    chunks = 32 if args.quick else 128
    with tempfile.TemporaryDirectory(prefix="dask_bench_") as tmp:
        tmp = Path(tmp)
        if args.input == "nifti":
            src = tmp / f"phantom{n}.nii"
            write_phantom_nifti(src, n)
        else:
            src = tmp / f"phantom{n}.ome.zarr"
            write_phantom_zarr(src, n, chunks=chunks)
        print(f"dask_bench: {n}³ phantom (make_phantom medium, float32 {n**3 * 4 / 1e6:.0f} MB, "
              f"{args.input}), chunks {chunks}³, {os.cpu_count()} cores")
        trees = [("", {})]
        if args.before_commit:
            from benchmarks.scene_open_bench import export_tree

            tree = export_tree(args.before_commit, tmp / "before_tree")
            trees.append((" before", {"PYTHONPATH": os.pathsep.join(
                [tree, str(REPO)] + [p for p in [os.environ.get("PYTHONPATH")] if p])}))
            print(f"A/B: each dask shape also with {args.before_commit}'s tagcast "
                  "(rows marked 'before'; it compiles its own kernels in its warm-up)")
        if args.potts_rounds:
            if len(trees) < 2:
                raise SystemExit("dask_bench: --potts-rounds needs --before-commit")
            potts_ab(n, chunks, args.potts_rounds, trees[1][1])
            return 0
        warm = tmp / f"warmup{WARM_EDGE}.ome.zarr"
        write_phantom_zarr(warm, WARM_EDGE, chunks=WARM_CHUNKS)
        print(f"every case: one untimed {WARM_EDGE}³ warm-up run in its process (on its "
              f"cluster), then {args.repeat} timed run(s), the cases taking turns round by round")
        shapes = [s for s in SHAPES if args.shapes is None or f"{s[0]}x{s[1]}" in args.shapes]
        specs = [{"name": "memory", "kind": "memory", "input": str(src),
                  "labels": str(tmp / "mem.npy")},
                 # the same on one thread: what one single-threaded worker has
                 {"name": "memory1", "kind": "memory", "input": str(src),
                  "labels": str(tmp / "mem1.npy"),
                  "env": {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}}]
        for workers, threads in shapes:
            for tag, env in trees:
                name = f"dask{workers}x{threads}{tag.replace(' ', '_')}"
                specs.append({"name": name, "kind": "dask", "input": str(src),
                              "workers": workers, "threads": threads, "chunks": chunks,
                              "warmup": str(warm), "output": str(tmp / f"{name}.ome.zarr"),
                              "labels": str(tmp / f"{name}.npy"), "env": env})
        res = run_interleaved(specs, args.repeat)
        ref, ref1 = res["memory"], res["memory1"]
        print(_row("in memory", ref) + _phases(ref))
        print(_row("in memory, one thread", ref1, ref) + _phases(ref1))
        for workers, threads in shapes:
            for tag, _ in trees:
                name = f"dask{workers}x{threads}{tag.replace(' ', '_')}"
                label = (f"dask local, {workers} worker{'s' * (workers > 1)} × {threads} "
                         f"thread{'s' * (threads > 1)}{tag}")
                print(_row(label, res[name], ref, ref1))
                print(_workers(res[name]))
                print(_agreement(tmp / "mem.npy", tmp / f"{name}.npy"))
            if len(trees) > 1:
                a, b = res[f"dask{workers}x{threads}"], res[f"dask{workers}x{threads}_before"]
                print(_ab(a, b))
        if args.big:
            big = tmp / "big.ome.zarr"
            t0 = time.perf_counter()
            write_big_zarr(big)
            size = BIG_EDGE ** 3 * 8
            print(f"big: {BIG_EDGE}³ float64 = {size / 2**30:.2f} GiB OME-Zarr written in "
                  f"{time.perf_counter() - t0:.0f} s")
            rows = {}
            for workers in (2, 1)[:1 if args.big_once else 2]:
                rows[workers] = run_case({"name": f"big{workers}", "kind": "dask",
                                          "input": str(big), "workers": workers, "chunks": 128,
                                          "memory_limit": "1.5GB",
                                          "output": str(tmp / f"big{workers}.ome.zarr")})
                print(_row(f"big, {workers} worker{'s' * (workers > 1)} of 1.5 GB",
                           rows[workers]))
                print(_workers(rows[workers]))
            if 1 in rows:
                print(f"    scaling 1 → 2 workers: wall(1) / wall(2) = {rows[1]['wall_s'] / rows[2]['wall_s']:.2f}"
                      f", CPU(1) / CPU(2) = {_cpu(rows[1]) / _cpu(rows[2]):.2f} (2 shared cores)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
