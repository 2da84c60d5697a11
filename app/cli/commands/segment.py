"""`tagcast segment IN -o OUT` — the paper's hybrid segmentation from the command line.

Reads any volume or 2D image ``tagcast.io.load_volume`` reads, runs :func:`segmentation.segment`,
writes the object IDs atomically with ``tagcast.io.write_labels`` (NIfTI/NRRD/``.seg.nrrd``/
MetaImage or a mask folder — ``OUT/``, one NIfTI per object — for 3D, a PNG of labels for 2D;
an existing OUT is kept unless ``--force``).  Beside a 2D OUT it also writes
``<stem>_overlay.png``: the label colours blended over the image.  Progress goes to stderr:
a live ``phase  NN%`` line on a terminal, one line per finished phase otherwise.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

from tagcast.cli.options import (PhaseProgress, check_dims, check_json_name,
                                 refuse_an_input_as_output)
from tagcast.errors import TagcastError
from tagcast.wording import count


def register(sub) -> None:
    p = sub.add_parser("segment", help="segment a volume or 2D image into object IDs",
                       description="Segment a volume or a 2D image into object IDs with the "
                       "paper's K-means-based hybrid segmentation (SOM centres, few k-means "
                       "rounds, majority vote, epsilon split).  ID 0 is the background.")
    p.add_argument("input", metavar="IN", help="volume (NIfTI, NRRD, DICOM, TIFF, .npy) or 2D "
                   "image (PNG, JPEG)")
    p.add_argument("-o", "--output", metavar="OUT", required=True,
                   help="labels to write: .nii.gz/.nii/.nrrd/.seg.nrrd/.mha for 3D, or a folder "
                   "name ending in / for one NIfTI mask per object; .png for 2D")
    p.add_argument("--k", type=int, default=5, metavar="K",
                   help="number of intensity clusters including the background (default 5; "
                   "0 = let the self-organising map propose k)")
    p.add_argument("--params", metavar="FILE.json", help="segmentation parameters (JSON object "
                   "of SegmentParams fields; unknown keys are an error)")
    p.add_argument("--report", metavar="FILE.json", help="also write the report (per-phase "
                   "times, SOM error, Fisher J, objects) as JSON")
    p.add_argument("--mask", metavar="FILE", help="labels on the same grid: only voxels with a "
                   "non-zero label are segmented")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.add_argument("--modality", choices=("auto", "ct", "mr", "microscopy", "photo", "generic"),
                   help="which defaults to use (default auto: detected from the image and "
                   "written to the report; overrides the --params file's value)")
    p.add_argument("--spatial-prior", choices=("vote", "mrf"), dest="spatial_prior",
                   help="phase 1.6: the paper's majority vote or a Potts MRF (default: the "
                   "modality's choice)")
    g = p.add_argument_group("out-of-core (docs/scale.md; needs tagcast[dask])")
    g.add_argument("--engine", choices=("memory", "dask"), default="memory",
                   help="memory (default): the whole volume in RAM; dask: chunk by chunk on a "
                   "dask.distributed cluster, for volumes larger than memory")
    g.add_argument("--scheduler", metavar="ADDRESS", help="dask scheduler to use (e.g. "
                   "tcp://host:8786); default: start a LocalCluster of --workers processes")
    g.add_argument("--workers", type=int, default=2, metavar="N",
                   help="worker processes of the LocalCluster (default 2)")
    g.add_argument("--memory-limit", metavar="SIZE", help="memory per LocalCluster worker, "
                   "e.g. 1.5GB (default: the machine's memory shared out)")
    g.add_argument("--threads-per-worker", type=int, metavar="N", help="task threads per "
                   "LocalCluster worker (default: the cores shared out among the workers)")
    g.add_argument("--chunks", default="128", metavar="N[,N,N]",
                   help="block edge in voxels (default 128: 2 M voxels a task)")
    g.add_argument("--connect-timeout", type=float, default=5.0, metavar="S",
                   help="seconds to wait for --scheduler (default 5)")
    from tagcast.cli.series_option import add_series_options

    add_series_options(p, image="input", image_name="IN")
    p.set_defaults(func=run)


def _palette(n: int):
    import colorsys

    import numpy as np

    cols = np.zeros((n, 3), np.uint8)
    for i in range(1, n):
        h = (i * 0.618033988749895) % 1.0  # golden-ratio hues: neighbours in ID look different
        cols[i] = [int(255 * c) for c in colorsys.hsv_to_rgb(h, 0.75, 1.0)]
    return cols


def overlay_rgb(image, labels, *, alpha: float = 0.45):
    """RGB uint8: the image (grey or colour, scaled to 0..255) with label colours blended in."""
    import numpy as np

    img = np.asarray(image, np.float32)
    lo, hi = float(np.percentile(img, 0.5)), float(np.percentile(img, 99.5))
    base = np.clip((img - lo) / (hi - lo) if hi > lo else img * 0, 0, 1) * 255
    if base.ndim == 2:
        base = np.repeat(base[..., None], 3, axis=-1)
    base = base[..., :3]
    cols = _palette(int(labels.max()) + 1).astype(np.float32)
    out = base.copy()
    fg = labels > 0
    out[fg] = (1 - alpha) * base[fg] + alpha * cols[labels[fg]]
    return np.round(out).astype(np.uint8)


def _overlay_path(out: Path) -> Path:
    name = out.name[:-4] if out.name.lower().endswith(".png") else out.stem
    return out.with_name(f"{name}_overlay.png")


def _write_all(writes) -> None:
    """Run ``(path, write)`` pairs in order; if one fails, remove the files the earlier ones
    created (files that existed before, replaced with --force, cannot be restored)."""
    created = []
    for path, write in writes:
        existed = path.exists()
        try:
            write()
        except BaseException as err:   # Ctrl+C too: "no output was written" must hold
            for done in created:
                try:
                    if done.is_dir():            # a mask folder
                        shutil.rmtree(done)
                    else:
                        done.unlink()
                except OSError:
                    pass
            if not isinstance(err, TagcastError):
                raise
            note = f" (removed {', '.join(str(c) for c in created)})" if created else ""
            raise TagcastError(f"{err}{note}") from None
        if not existed:
            created.append(path)


#: the options only the dask engine reads, with their defaults (a value other than the default
#: was given by the user)
DASK_ONLY = (("--scheduler", "scheduler", None), ("--workers", "workers", 2),
             ("--memory-limit", "memory_limit", None), ("--threads-per-worker", "threads_per_worker", None),
             ("--chunks", "chunks", "128"), ("--connect-timeout", "connect_timeout", 5.0))


def refuse_dask_options_without_dask(args) -> None:
    """One line when a dask-engine option is given without ``--engine dask``: the memory engine
    ran and ignored it (``--threads-per-worker 2`` segmented in memory, silently)."""
    given = [flag for flag, dest, default in DASK_ONLY if getattr(args, dest, default) != default]
    if given:
        raise TagcastError(f"{', '.join(given)} {'is an option' if len(given) == 1 else 'are options'} "
                           "of --engine dask (the default engine, memory, runs in this process); "
                           "add --engine dask, or leave "
                           f"{'it' if len(given) == 1 else 'them'} out")


def run(args) -> int:
    import json


    from tagcast import io as tio
    from tagcast.atomic import atomic_write_text
    from tagcast.model.labels import labels_from_array
    from tagcast.model.volume import Volume

    import tagcast.segmentation as seg

    from tagcast.atomic import check_writable
    from tagcast.io.writers import check_labels_output

    # --force replaces an earlier output, never an input (it replaced the scan itself)
    refuse_an_input_as_output((("OUT", args.output), ("--report", args.report)),
                              (("IN", args.input), ("--mask", args.mask), ("--params", args.params)))
    check_json_name("--report", args.report)      # both engines: before any work
    if getattr(args, "engine", "memory") == "dask":   # out-of-core: segment_dask.py
        from tagcast.cli.commands.segment_dask import run_dask

        return run_dask(args)
    refuse_dask_options_without_dask(args)
    # every output is checked before any work: a bad path fails now, not after segmenting
    kind, out = check_labels_output(args.output, force=args.force)
    out_name = os.path.expanduser(args.output)   # keeps the "/" of a mask folder
    rpath = None
    if args.report:
        if kind == "mask-folder" and Path(args.report).expanduser().resolve().parent == out.resolve():
            raise TagcastError("--report is inside the mask folder OUT, which holds masks only; "
                               "write the report beside it", path=args.report)
        rpath = check_writable(args.report, force=args.force, what="the --report file")
        if rpath.resolve() == out.resolve():
            raise TagcastError("--report names the labels output; give the report its own file",
                               path=rpath)
    if args.k < 0 or args.k == 1:
        raise TagcastError(f"--k {args.k}: give 2 or more clusters (or 0 to let the map choose)")
    params = seg.SegmentParams()
    if args.params:
        ppath = Path(args.params).expanduser()
        try:
            params = seg.SegmentParams.from_json(ppath.read_bytes())
        except OSError as err:
            raise TagcastError(f"cannot read parameters: {err.strerror}", path=ppath) from None
        except seg.SegmentationError as err:
            raise TagcastError(str(err), path=ppath) from None
    if getattr(args, "modality", None):
        params = params.replace(modality=args.modality)
    if getattr(args, "spatial_prior", None):
        params = params.replace(spatial_prior=args.spatial_prior)

    vol = tio.load_volume(args.input)
    check_dims(kind, None, out, is_2d=vol.is_2d, what="the input is a 2D image, so are its labels")
    overlay = _overlay_path(out) if vol.is_2d else None
    if overlay is not None:
        check_writable(overlay, force=args.force, what="the overlay beside OUT")
    for w in vol.metadata.get("warnings", []):
        sys.stderr.write(f"tagcast: warning: {w}\n")
    mask = None
    if args.mask:
        mask = tio.load_labels(args.mask, like=vol).ids > 0
        if not mask.any():
            raise TagcastError("the mask has no non-zero voxels; nothing to segment",
                               path=args.mask)
    from tagcast.cli.compile_notice import SEGMENT_KERNELS, say_if_compiling

    say_if_compiling(SEGMENT_KERNELS)    # a first run compiles for a minute: say so
    try:
        res = seg.segment(vol.data, k=args.k or None, params=params, spacing=vol.spacing,
                          channel_axis=vol.channel_axis, mask=mask, progress=PhaseProgress())
    except seg.SegmentationError as err:
        raise TagcastError(str(err), path=args.input) from None

    lv = labels_from_array(res.labels, affine=vol.affine, spacing=vol.spacing,
                           metadata={"source": "tagcast segment",   # written on the input's grid
                                     "source_grid": vol.metadata.get("source_grid")})
    # all outputs or none: build everything first, then write; a failed write removes the
    # outputs this run already created
    writes = [(out, lambda: tio.write_labels(lv, out_name, force=args.force))]
    if overlay is not None:
        rgb = Volume(data=overlay_rgb(vol.data, res.labels), spacing=vol.spacing,
                     affine=vol.affine, source_orientation="")
        writes.append((overlay, lambda: tio.write_volume(rgb, overlay, force=args.force)))
    if rpath is not None:
        text = json.dumps({"input": str(args.input), "output": str(out), **res.to_dict(),
                           "engine": {"name": "memory"}}, indent=2)
        writes.append((rpath, lambda: atomic_write_text(rpath, text, force=args.force)))
    _write_all(writes)
    written = out
    rep = res.report
    print(f"{written}: {count(len(res.objects), 'object')} from k={rep.k_used} clusters "
          f"({rep.split_created} added by the epsilon split, {rep.neck_split_created} by the "
          f"neck split; modality {rep.modality}: {rep.modality_reason}) in "
          f"{rep.total_seconds:.2f} s")
    if overlay is not None:
        print(f"{overlay}: overlay")
    for w in rep.warnings:
        sys.stderr.write(f"tagcast: warning: {w}\n")
    for o in res.objects[:20]:
        size = (f"{o.volume_ml * 1000:10.1f} mm²" if vol.is_2d  # 2D: area (1 mm deep pixels)
                else f"{o.volume_ml:10.2f} mL ")
        voxels = count(o.voxel_count, "pixel" if vol.is_2d else "voxel", spec="9d")
        print(f"  id {o.id:3d}: {voxels:<16} {size}  mean {o.mean_intensity:9.1f}")
    if len(res.objects) > 20:
        print(f"  … {len(res.objects) - 20} more (see --report)")
    return 0
