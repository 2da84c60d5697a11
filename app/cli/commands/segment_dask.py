"""``tagcast segment IN -o OUT --engine dask``: the chunked segmentation on a dask cluster.

Not a sub-command of its own: :mod:`tagcast.cli.commands.segment` hands over here when
``--engine dask`` is given.  Without ``--scheduler`` a ``distributed.LocalCluster`` of
``--workers`` processes (``--memory-limit`` each) runs the tasks; with it, that scheduler's
workers do (they must have tagcast installed and see IN, OUT's folder and the scratch folder
beside OUT).  OUT: an OME-Zarr label image (``.ome.zarr``) for any size, or a labels file
(NIfTI, NRRD, …) when the labels fit in memory.  Progress goes to stderr as for the in-memory
engine; ``--report`` says which engine ran, on which cluster, and what it did.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

from tagcast.errors import TagcastError
from tagcast.wording import count


def _fit_chunks(chunks, shape) -> tuple:
    return tuple(min(c, int(n)) for c, n in zip(chunks, shape))


def _params(args):
    import tagcast.segmentation as seg

    if args.k < 0 or args.k == 1:
        raise TagcastError(f"--k {args.k}: give 2 or more clusters (or 0 to let the map choose)")
    if not args.params:
        return seg.SegmentParams()
    ppath = Path(args.params).expanduser()
    try:
        return seg.SegmentParams.from_json(ppath.read_bytes())
    except OSError as err:
        raise TagcastError(f"cannot read parameters: {err.strerror}", path=ppath) from None
    except seg.SegmentationError as err:
        raise TagcastError(str(err), path=ppath) from None


def run_dask(args) -> int:
    """The ``--engine dask`` path of ``tagcast segment``."""
    from tagcast.cli.options import PhaseProgress
    from tagcast.dask_engine import chunk_shape
    from tagcast.dask_engine import (ClusterOptions, check_output, dask_client, describe,
                                     parse_memory, run_chunked, scratch_beside, write_outputs)
    from tagcast.atomic import atomic_write_text, check_writable
    from tagcast.io.chunked import open_chunked

    if args.mask:
        raise TagcastError("--mask is not supported with --engine dask yet; crop the volume or "
                           "use --engine memory")
    chunks = chunk_shape(args.chunks)
    params = _params(args)
    try:
        from tagcast.segmentation.chunked import check_params
    except ImportError:
        raise TagcastError("--engine dask needs tagcast's optional dask support: "
                           "pip install 'tagcast[dask]'") from None
    try:
        check_params(params)
    except Exception as err:  # SegmentationError: a field this engine cannot run
        raise TagcastError(str(err), path=args.params) from None
    kind, out = check_output(args.output, force=args.force)
    if kind == "png":        # the chunked engine reads 3D volumes only
        raise TagcastError("PNG holds 2D labels only; --engine dask segments 3D volumes: use "
                           ".nii.gz, .nrrd or .seg.nrrd", path=out)
    rpath = None
    if args.report:
        rpath = check_writable(args.report, force=args.force, what="the --report file")
    parse_memory(args.memory_limit)
    opts = ClusterOptions(scheduler=args.scheduler, workers=args.workers,
                          memory_limit=args.memory_limit, connect_timeout=args.connect_timeout,
                          threads_per_worker=args.threads_per_worker)
    scratch = scratch_beside(out)
    progress = PhaseProgress()
    if args.scheduler is None:   # a LocalCluster's workers share this machine's kernel cache
        from tagcast.cli.compile_notice import DASK_KERNELS, say_if_compiling

        say_if_compiling(DASK_KERNELS, workers=True)
    try:
        with dask_client(opts) as client:
            cluster = describe(client, opts)
            if args.scheduler is not None:  # its workers' caches are their own: ask them
                from tagcast.cli.compile_notice import DASK_KERNELS, say_if_workers_compile
                from tagcast.dask_engine import workers_missing_kernels

                say_if_workers_compile(workers_missing_kernels(client, DASK_KERNELS),
                                       DASK_KERNELS, n_workers=len(cluster["workers"]))
            scratch.mkdir(parents=True, exist_ok=True)
            vol = open_chunked(args.input, chunks=chunks, scratch=scratch,
                               progress=lambda f: progress("read", f))
            if vol.data.chunks and _fit_chunks(chunks, vol.data.shape) != chunks:
                vol.data = vol.data.rechunk(_fit_chunks(chunks, vol.data.shape))
            for w in vol.metadata.get("warnings", []):
                sys.stderr.write(f"tagcast: warning: {w}\n")
            res = run_chunked(vol, k=args.k or None, params=params,
                              chunks=chunks, scratch=scratch, progress=progress)
            write_outputs(res, out, str(Path(args.output).expanduser()), kind=kind, volume=vol,
                          force=args.force)
            engine = dict(res.engine, **cluster, memory_limit=args.memory_limit,
                          input_staged=vol.staged)
            if rpath is not None:
                text = json.dumps({"input": str(args.input), "output": str(out),
                                   **res.to_dict(), "engine": engine}, indent=2)
                atomic_write_text(rpath, text, force=args.force)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    rep = res.report
    print(f"{out}: {count(len(res.objects), 'object')} from k={rep.k_used} clusters "
          f"({rep.split_created} added by the epsilon split, {rep.neck_split_created} by the neck "
          f"split; modality {rep.modality}: {rep.modality_reason}) in {rep.total_seconds:.2f} s "
          f"(dask, {count(len(cluster['workers']), 'worker')}, {count(res.engine['blocks'], 'block')} of "
          f"{'×'.join(map(str, res.engine['chunks']))})")
    for w in rep.warnings:
        sys.stderr.write(f"tagcast: warning: {w}\n")
    for o in res.objects[:20]:
        print(f"  id {o.id:3d}: {count(o.voxel_count, 'voxel', spec='9d'):<16} {o.volume_ml:10.2f} mL   mean "
              f"{o.mean_intensity:9.1f}")
    if len(res.objects) > 20:
        print(f"  … {len(res.objects) - 20} more (see --report)")
    return 0
