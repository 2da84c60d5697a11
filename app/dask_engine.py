"""The dask engine of ``tagcast segment --engine dask`` and ``tagcast.segment(engine="dask")``.

Connects to a dask.distributed scheduler (``--scheduler ADDRESS``) or starts a
``distributed.LocalCluster`` of worker processes, opens the input as a dask array
(:mod:`tagcast.io.chunked`), runs :func:`tagcast.segmentation.chunked.segment_chunked` on it
with its scratch stores beside the output, and writes the labels: always possible as an
OME-Zarr label image, as NIfTI/NRRD/… when they fit in memory.  Every output goes to a
temporary name first and is renamed into place only when the whole run succeeded, so a worker
that dies or a scheduler that goes away leaves no half-written output.  Needs ``tagcast[dask]``.
"""

from __future__ import annotations

import os
import shutil
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tagcast.errors import TagcastError

INSTALL_HINT = "pip install 'tagcast[dask]'"
#: a result up to this many bytes may be written to a one-file format (it is assembled in RAM)
IN_MEMORY_OUTPUT_BYTES = 2 << 30


@dataclass
class ClusterOptions:
    """Where the tasks run: ``scheduler`` address (None = a LocalCluster of ``workers``
    processes with ``memory_limit`` each, e.g. "1.5GB", and ``threads_per_worker`` threads
    each: None = the machine's cores shared out, as dask's own LocalCluster does),
    ``connect_timeout`` in seconds.  A remote scheduler's workers keep the threads they were
    started with."""

    scheduler: str | None = None
    workers: int = 2
    memory_limit: str | None = None
    connect_timeout: float = 5.0
    threads_per_worker: int | None = None


def _distributed():
    try:
        import dask  # noqa: F401
        import distributed
    except ImportError:
        raise TagcastError(f"--engine dask needs tagcast's optional dask support: "
                           f"{INSTALL_HINT}") from None
    return distributed


def parse_memory(size) -> int | None:
    """Bytes of a size such as "1.5GB" / "800MiB" (None stays None); TagcastError if bad."""
    if size is None:
        return None
    from dask.utils import parse_bytes

    try:
        n = int(parse_bytes(str(size)))
    except (ValueError, TypeError):
        raise TagcastError(f"--memory-limit {size!r} is not a size; write e.g. 1.5GB or "
                           "800MiB") from None
    if n < (64 << 20):
        raise TagcastError(f"--memory-limit {size!r} is below 64 MB; a worker needs more")
    return n


@contextmanager
def dask_client(opts: ClusterOptions):
    """A connected ``distributed.Client`` (and the LocalCluster it started, closed after)."""
    distributed = _distributed()
    cluster = None
    if opts.scheduler:
        try:
            client = distributed.Client(opts.scheduler, timeout=opts.connect_timeout,
                                        set_as_default=True)
        except (OSError, TimeoutError, ValueError) as err:
            msg = " ".join(str(err).split())[:160]
            raise TagcastError(f"cannot reach the dask scheduler at {opts.scheduler} within "
                               f"{opts.connect_timeout:g} s ({msg}); start one with `dask "
                               "scheduler` or check the address") from None
    else:
        if not 1 <= int(opts.workers) <= 512:
            raise TagcastError(f"--workers {opts.workers}: give 1 to 512 worker processes")
        limit = parse_memory(opts.memory_limit)
        threads = worker_threads(opts)
        cluster = distributed.LocalCluster(
            n_workers=int(opts.workers), threads_per_worker=threads, processes=True,
            memory_limit=limit if limit is not None else "auto",
            # the scheduler's HTTP server starts even without a dashboard; on the default port
            # 8787, held by any other cluster, distributed prints a 4-line "Port 8787 is already
            # in use" warning: a free local port instead
            dashboard_address="127.0.0.1:0",
            host="127.0.0.1", silence_logs=40,
            env=_worker_env(threads))
        client = distributed.Client(cluster, set_as_default=True)
    try:
        from tagcast import dask_workers

        dask_workers.register(client)  # numba's cache as forgiving in the workers as here
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def workers_missing_kernels(client, kernels) -> dict:
    """``{worker address: [kernel names]}`` of the workers whose own numba cache lacks some of
    ``kernels`` (each worker looks in its own cache: a remote cluster's are not this
    machine's); {} when every worker has them, or when the workers cannot be asked."""
    from tagcast import dask_workers

    try:
        found = client.run(dask_workers.uncached_here, [list(k) for k in kernels])
    except Exception:  # noqa: BLE001 - the check only decides whether to say a wait comes
        return {}
    return {addr: names for addr, names in found.items() if names}


def worker_threads(opts: ClusterOptions) -> int:
    """Task threads per LocalCluster worker: ``opts.threads_per_worker``, else dask's own
    default (``ceil(cores / workers)``, as ``distributed.LocalCluster`` does), so that one worker on
    a 2-core machine runs two block tasks at once as the in-memory engine's kernels use both
    cores.  One thread where numba has no thread-safe threading layer (below)."""
    import math

    from dask.system import CPU_COUNT

    n = opts.threads_per_worker
    if n is not None and not 1 <= int(n) <= 256:
        raise TagcastError(f"--threads-per-worker {n}: give 1 to 256 threads")
    threads = int(n) if n is not None else max(1, math.ceil(CPU_COUNT / max(1, int(opts.workers))))
    return threads if threads == 1 or _threadsafe_numba() else 1


def _threadsafe_numba() -> bool:
    """numba has the OpenMP or TBB threading layer: two tasks of one worker may then launch
    parallel kernels at once (its fallback, ``workqueue``, aborts the process when they do)."""
    import importlib

    for layer in ("tbbpool", "omppool"):
        try:
            importlib.import_module(f"numba.np.ufunc.{layer}")
            return True
        except (ImportError, OSError):
            continue
    return False


def _worker_env(threads: int) -> dict:
    """The LocalCluster workers' environment: one numba thread per task thread (the tasks
    are the parallelism; a parallel kernel's launch costs ~25 ms on a loaded machine, ×3 on a
    2 M-voxel block), and with several task threads a thread-safe numba layer; the kernels
    the block tasks call are ``nogil``, so the threads run them side by side."""
    env = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    if threads > 1:
        env["NUMBA_THREADING_LAYER"] = "threadsafe"
    return env


def describe(client, opts: ClusterOptions) -> dict:
    """The cluster as the report states it: scheduler, workers (threads, memory limit)."""
    info = client.scheduler_info()
    workers = [{"address": a, "threads": w.get("nthreads"),
                "memory_limit": w.get("memory_limit")} for a, w in info["workers"].items()]
    return {"scheduler": opts.scheduler or "LocalCluster", "address": info.get("address"),
            "workers": workers}


def scratch_beside(out: Path) -> Path:
    """The run's scratch folder beside OUT (so it is on the same file system as OUT, which
    remote workers must share)."""
    return out.with_name(f".{out.name}.scratch-{os.getpid()}")


def _failure(err, doing: str = "segmenting") -> TagcastError | None:
    """A one-line TagcastError for a cluster failure while ``doing`` ("segmenting", "writing
    the output"), or None for other exceptions."""
    name = type(err).__name__
    if name == "KilledWorker":
        return TagcastError(f"a dask worker died while {doing}, and the task failed on the "
                            "retries too (out of memory? raise --memory-limit or lower "
                            f"--chunks); nothing was written ({' '.join(str(err).split())[:160]})")
    if name in ("ClusterLost", "NoValidWorkerError"):
        return TagcastError(f"the dask cluster lost its workers while {doing} ("
                            f"{' '.join(str(err).split())[:160]}); nothing was written — start "
                            "workers again, or wait longer with DASK_TAGCAST__NO_WORKERS_TIMEOUT="
                            "<seconds>")
    if name in ("CommClosedError", "FutureCancelledError", "CancelledError") or isinstance(
            err, (OSError, TimeoutError)):
        return TagcastError(f"the dask cluster went away while {doing} ({name}: "
                            f"{' '.join(str(err).split())[:160]}); nothing was written")
    return None


def run_chunked(volume, *, k, params, chunks, scratch: Path, progress=None, cancel=None):
    """``segment_chunked`` on a :class:`~tagcast.io.chunked.ChunkedVolume`; SegmentationError
    and cluster failures become TagcastError."""
    from tagcast import segmentation as seg
    from tagcast.segmentation.chunked import segment_chunked

    try:
        return segment_chunked(volume.data, k=k, params=params, spacing=volume.spacing,
                               scratch=scratch, progress=progress, cancel=cancel,
                               staged=_staged_store(volume))
    except seg.SegmentationError as err:
        raise TagcastError(str(err)) from None
    except Exception as err:  # noqa: BLE001 - distributed raises many types
        failure = _failure(err)
        if failure is None:
            raise
        raise failure from None


def _staged_store(volume):
    """The scratch store a staged input was copied into (``volume.data`` reads it, perhaps
    rechunked: the same voxels): the engine's filters then read that copy instead of making
    a second one.  None for an input read in place (a zarr)."""
    store = getattr(volume, "store", None) if getattr(volume, "staged", False) else None
    return None if store is None else Path(store)


def write_outputs(result, out: Path, out_name: str, *, kind: str, volume, force: bool,
                  progress=None) -> None:
    """Write the labels to OUT: an OME-Zarr label image (``.zarr``), or any labels format
    ``write_labels`` knows when they fit in memory; via a temporary name, then renamed."""
    from tagcast.io.chunked import write_label_zarr

    if out.name.lower().endswith(".zarr"):
        from tagcast.atomic import atomic_write_store

        try:  # the pyramid is computed on the cluster: its failures as the phases' are
            atomic_write_store(out, lambda tmp: write_label_zarr(
                tmp, result.labels.path, affine=volume.affine, spacing=volume.spacing,
                progress=progress), force=force)
        except TagcastError:
            raise
        except Exception as err:  # noqa: BLE001 - distributed raises many types
            failure = _failure(err, "writing the output")
            if failure is None:
                raise
            raise failure from None
        return
    grid = result.labels.grid
    nbytes = int(np.prod(grid.shape)) * result.labels.dtype.itemsize
    if nbytes > IN_MEMORY_OUTPUT_BYTES:
        raise TagcastError(f"the labels ({nbytes / 2**30:.1f} GiB) are too big to assemble in "
                           f"memory for {kind}; write an OME-Zarr (OUT ending in .ome.zarr)",
                           path=out)
    from tagcast import io as tio
    from tagcast.model.labels import labels_from_array

    arr = result.labels.read(tuple(slice(0, n) for n in grid.shape))
    lv = labels_from_array(arr, affine=volume.affine, spacing=volume.spacing,
                           metadata={"source": "tagcast segment --engine dask",
                                     "source_grid": volume.metadata.get("source_grid")})
    tio.write_labels(lv, out_name, force=force)


def check_output(path, *, force: bool):
    """``(kind, out)`` for the dask engine's OUT, checked before any work: a ``.zarr`` folder
    (OME-Zarr label image) or any labels file name ``check_labels_output`` accepts."""
    from tagcast.io.writers import check_labels_output

    p = Path(os.path.expanduser(str(path)))
    if p.name.lower().endswith(".zarr"):
        if p.exists() and not p.is_dir():
            raise TagcastError("exists and is a file, not a zarr folder; remove it first", path=p)
        if p.exists() and not force:
            raise TagcastError("exists; pass --force to replace it", path=p)
        parent = p.expanduser().resolve().parent
        if not parent.is_dir() or not os.access(parent, os.W_OK):
            raise TagcastError(f"the folder {parent} does not exist or is not writable", path=p)
        return "ome-zarr", p
    kind, out = check_labels_output(path, force=force)
    if kind == "mask-folder":
        raise TagcastError("--engine dask writes an OME-Zarr (.ome.zarr) or one labels file, "
                           "not a mask folder", path=path)
    return kind, out


def segment_api(source, *, k=5, params=None, spacing=None, progress=None, cancel=None,
                scheduler=None, workers: int = 2, memory_limit=None, chunks=128, output=None,
                force: bool = False, scratch=None, connect_timeout: float = 5.0,
                threads_per_worker: int | None = None):
    """``tagcast.segment(..., engine="dask")``: ``source`` is a path (read chunk by chunk),
    a Volume or an array (copied into a scratch store).  Returns the backend's
    ``SegmentResult`` with ``.engine`` (how it ran); ``.labels`` is in memory unless the labels
    are bigger than :data:`IN_MEMORY_OUTPUT_BYTES` (then None: give ``output=``, e.g. an
    ``.ome.zarr``, to keep them)."""
    import tempfile

    from tagcast import segmentation as seg
    from tagcast.io.chunked import ChunkedVolume, open_chunked, stage_array
    from tagcast.model.volume import Volume

    shape3 = chunk_shape(",".join(map(str, chunks)) if isinstance(chunks, (tuple, list))
                         else chunks)
    if isinstance(params, dict):
        params = seg.SegmentParams(**params)
    kind = out = None
    if output is not None:
        kind, out = check_output(output, force=force)
    opts = ClusterOptions(scheduler=scheduler, workers=workers, memory_limit=memory_limit,
                          connect_timeout=connect_timeout, threads_per_worker=threads_per_worker)
    tmp = Path(scratch) if scratch is not None else Path(tempfile.mkdtemp(prefix="tagcast-dask-"))
    work = tmp / f"run-{os.getpid()}"
    try:
        with dask_client(opts) as client:
            cluster = describe(client, opts)
            work.mkdir(parents=True, exist_ok=True)
            if isinstance(source, (str, os.PathLike)):
                vol = open_chunked(source, chunks=shape3, scratch=work)
            else:

                data = source.data if isinstance(source, Volume) else np.asarray(source)
                sp = spacing or (source.spacing if isinstance(source, Volume) else (1.0,) * 3)
                aff = source.affine if isinstance(source, Volume) else np.diag(list(sp) + [1.0])
                if data.ndim != 3:
                    raise TagcastError(f"engine='dask' segments 3D grey volumes, got shape "
                                       f"{data.shape}; use engine='memory'")
                fit = tuple(min(c, n) for c, n in zip(shape3, data.shape))
                store = stage_array(data, work / "input.zarr", fit)
                from tagcast.segmentation.chunked import from_zarr

                vol = ChunkedVolume(data=from_zarr(store), affine=aff,
                                    spacing=tuple(float(s) for s in sp), staged=True,
                                    store=store)
            if spacing is not None:
                vol.spacing = tuple(float(s) for s in spacing)
            res = run_chunked(vol, k=k, params=params, chunks=shape3, scratch=work,
                              progress=progress, cancel=cancel)
            if out is not None:
                write_outputs(res, out, str(output), kind=kind, volume=vol, force=force)
            grid = res.labels.grid
            fits = int(np.prod(grid.shape)) * res.labels.dtype.itemsize <= IN_MEMORY_OUTPUT_BYTES
            labels = res.labels.read(tuple(slice(0, n) for n in grid.shape)) if fits else None
    finally:
        shutil.rmtree(work, ignore_errors=True)
        if scratch is None:
            shutil.rmtree(tmp, ignore_errors=True)
    from tagcast.segmentation.pipeline import SegmentResult

    result = SegmentResult(labels=labels, objects=res.objects, report=res.report,
                           som_codebook=res.som_codebook, som_hits=res.som_hits,
                           centres=res.centres, params=res.params)
    result.engine = dict(res.engine, **cluster, memory_limit=memory_limit)
    return result


def chunk_shape(text) -> tuple:
    """``--chunks``: one edge (``128``) or three (``64,256,256``), each 16..1024."""
    try:
        parts = [int(v) for v in str(text).split(",")]
    except ValueError:
        raise TagcastError(f"--chunks {text!r}: give one chunk edge in voxels (e.g. 128) or "
                           "three (e.g. 64,256,256)") from None
    if len(parts) == 1:
        parts = parts * 3
    if len(parts) != 3 or not all(16 <= v <= 1024 for v in parts):
        raise TagcastError(f"--chunks {text!r}: each edge must be 16..1024 voxels (one or "
                           "three of them)")
    return tuple(parts)
