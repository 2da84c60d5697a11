"""`tagcast convert` — write a volume (and its labels) as an OME-Zarr multiscale image.

``tagcast convert IN [--labels L] -o OUT.ome.zarr [--chunks 128] [--levels N] [--force]``

IN is anything tagcast reads (an uncompressed NIfTI is memory-mapped, so the volume is written
chunk by chunk, never held whole).  OUT is an OME-Zarr (NGFF 0.5, zarr v3) folder: the image's
levels (intensity averaged 2×2×2 per level), axes z, y, x in millimetres with each level's scale
and translation from the volume's geometry, and with labels a ``labels/labels`` image (levels by
the rarest-present rule, never averaged; ``image-label`` colours and names from the label file
or ``--lut``).  Progress goes to stderr.  OUT is written into a temporary folder beside it and
renamed when complete, so an interrupted run leaves no half-written OUT; an existing OUT is
replaced only with ``--force``.  Needs the optional zarr support (``pip install 'tagcast[zarr]'``).
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

from tagcast.errors import TagcastError
from tagcast.wording import count


def register(sub) -> None:
    p = sub.add_parser("convert", help="write a volume (+ labels) as an OME-Zarr multiscale image",
                       description="Convert a volume and optional labels to an OME-Zarr "
                       "multiscale image (NGFF 0.5) with a labels group.")
    p.add_argument("path", metavar="IN", help="volume file or folder (any format tagcast reads)")
    p.add_argument("--labels", metavar="L", help="label file on the same grid as IN, or a DICOM SEG "
                   "(its frames placed by position on IN's grid)")
    p.add_argument("--lut", metavar="FILE", help="names and colours for the labels (any LUT tagcast reads)")
    p.add_argument("-o", "--output", metavar="OUT.ome.zarr", required=True, help="output folder")
    p.add_argument("--chunks", type=int, default=128, metavar="N", help="chunk edge in voxels (default 128)")
    p.add_argument("--levels", type=int, default=None, metavar="N",
                   help="number of resolution levels (default: an OME-Zarr IN's own number, "
                   "else halve until the volume is ~64 voxels)")
    p.add_argument("--force", action="store_true", help="replace OUT if it exists")
    from tagcast.cli.series_option import add_series_options

    add_series_options(p, image="path", labels="labels", image_name="IN")
    p.set_defaults(func=run)


def check_output(out: Path, *, force: bool) -> None:
    """Refuse a bad OUT before any work starts."""
    if not out.name.lower().endswith(".zarr"):
        raise TagcastError(f"{out}: the output must be a .ome.zarr (or .zarr) folder")
    if out.exists() and not force:
        raise TagcastError(f"{out} exists; pass --force to replace it")
    if out.exists() and not out.is_dir():
        raise TagcastError(f"{out} exists and is a file, not a zarr folder; remove it first")
    if out.is_dir() and os.listdir(out):
        _check_replaceable(out)
    from tagcast.atomic import refuse_a_missing_folder

    refuse_a_missing_folder(out)      # a path under a file is said as such
    parent = out.parent if str(out.parent) else Path(".")
    if not os.access(parent, os.W_OK):
        raise TagcastError(f"cannot write in {parent}: Permission denied; choose another folder",
                           path=out)
    from tagcast.atomic import MAX_NAME_BYTES
    from tagcast.output_claim import claim_output

    if len(os.fsencode(out.name)) > MAX_NAME_BYTES:
        raise TagcastError(f"the output name is {len(os.fsencode(out.name))} bytes long; file "
                           f"systems allow 255 and tagcast needs room for its temporary name: "
                           f"use at most {MAX_NAME_BYTES}")
    claim_output(out)   # a second convert to OUT now is refused, not raced
    if out.exists() and not force:   # another run finished it between the check and the claim
        from tagcast.output_claim import release_output

        release_output(out)
        raise TagcastError(f"{out} exists; pass --force to replace it")


#: what a zarr store written by tagcast (or ome-zarr) holds at its top level
_ZARR_TOP = {"zarr.json", ".zgroup", ".zattrs", ".zarray", ".zmetadata", "labels", "OME"}


def _check_replaceable(out: Path) -> None:
    """--force replaces a zarr store, never a folder that happens to end in .zarr and holds
    other things (it would be deleted whole)."""
    from tagcast.io.zarr_io import is_zarr_folder

    names = sorted(os.listdir(out))
    if not is_zarr_folder(out):
        raise TagcastError(f"{out} exists and is not a zarr store (it holds {names[0]!r}, no "
                           "zarr.json/.zgroup); it is not replaced even with --force: choose "
                           "another name")
    others = [n for n in names if n not in _ZARR_TOP and not n.isdigit()
              and not (n.startswith("s") and n[1:].isdigit())]
    if others:
        raise TagcastError(f"{out} holds {others[0]!r}, which is not part of an OME-Zarr image; "
                           "it is not replaced even with --force: move it out or choose "
                           "another name")


def run(args) -> int:
    """Load IN (+ labels), write OUT atomically; returns 0 (errors are TagcastError)."""
    from tagcast.io.zarr_io import _zarr

    from tagcast.cli.options import refuse_an_input_as_output

    out = Path(args.output)
    # --force replaces an earlier output, never an input: `convert X.ome.zarr -o X.ome.zarr
    # --force` rebuilt X from its level 0 alone and lost its other levels
    refuse_an_input_as_output((("OUT", args.output),),
                              (("IN", args.path), ("--labels", args.labels), ("--lut", args.lut)))
    check_output(out, force=args.force)
    if not 8 <= args.chunks <= 1024:
        raise TagcastError(f"--chunks {args.chunks}: give a chunk edge of 8..1024 voxels")
    if args.levels is not None and not 1 <= args.levels <= 12:
        raise TagcastError(f"--levels {args.levels}: give 1..12 levels")
    _zarr()  # the clean "pip install 'tagcast[zarr]'" error before loading anything
    from tagcast.cli.options import refuse_an_image
    from tagcast.io import load_labels, load_volume

    vol = load_volume(args.path)
    if vol.is_2d:
        raise TagcastError(f"{args.path}: is a 2D image; convert needs a 3D volume")
    labels = load_labels(args.labels, like=vol) if args.labels else _labels_inside(args.path, vol)
    if args.labels:
        refuse_an_image(labels, args.labels, "--labels", "give the scan as IN and the label file with --labels")
    lut = None
    if labels is not None:
        from tagcast.model.lut import LookupTable

        if args.lut:
            from tagcast.model.lut_files import load_lut_arg

            lut = load_lut_arg(args.lut, labels)
            for warning in lut.warnings:
                sys.stderr.write(f"tagcast: warning: {warning}\n")
        else:
            lut = LookupTable.for_labels(labels)
    for obj in (vol, labels):
        for warning in (getattr(obj, "metadata", None) or {}).get("warnings", []):
            sys.stderr.write(f"tagcast: warning: {warning}\n")
    write_atomically(out, vol, labels, lut=lut, chunks=args.chunks,
                     n_levels=args.levels or _levels_of_an_ome_zarr(args.path), force=args.force)
    from tagcast.io.zarr_io import level_count

    shapes = level_count(out)
    sys.stdout.write(f"wrote {out}: {count(len(shapes), 'level')} "
                     f"({', '.join('×'.join(map(str, s)) for s in shapes)})"
                     + (f", labels/labels with {count(labels.n_ids - 1, 'label value')}" if labels is not None else "")
                     + "\n")
    return 0


def _levels_of_an_ome_zarr(path) -> int | None:
    """An OME-Zarr IN's own number of levels (rewriting a 3-level 40³ store gave 1 level, the
    default for its size: its pyramid was dropped), else None (the default for the size)."""
    from tagcast.io.load import detect_format

    if detect_format(Path(path)) != "zarr":
        return None
    from tagcast.io.zarr_io import level_count

    return min(len(level_count(path)), 12)


def _labels_inside(path, vol):
    """The first label image of an OME-Zarr IN (its labels/ group), else None."""
    from tagcast.io.load import detect_format

    if detect_format(Path(path)) != "zarr":
        return None
    from tagcast.io import load_labels
    from tagcast.io.zarr_io import labels_path

    lp = labels_path(path)
    return None if lp is None else load_labels(lp, like=vol)


def remove_stale_partials(out: Path) -> list[Path]:
    """Remove ``.OUT.partial-PID`` / ``.OUT.old-PID`` folders (older tagcast's temporaries)
    whose process is gone."""
    from tagcast.output_claim import process_alive

    removed = []
    try:
        names = os.listdir(out.parent)
    except OSError:
        return removed
    for name in names:
        for mark in (".partial-", ".old-"):
            head = f".{out.name}{mark}"
            pid = name[len(head):]
            if name.startswith(head) and pid.isdigit() and not process_alive(int(pid)):
                shutil.rmtree(out.parent / name, ignore_errors=True)
                removed.append(out.parent / name)
    return removed


def write_atomically(out: Path, vol, labels, *, lut, chunks: int, n_levels, force: bool) -> None:
    """Write into ``.tagcast-p<pid>-<hex>-OUT`` beside OUT, then rename it into place."""
    from dask.diagnostics import ProgressBar

    from tagcast.io.zarr_io import write_ome_zarr

    from tagcast.atomic import atomic_write_store

    remove_stale_partials(out)
    atomic_write_store(out, lambda tmp: write_ome_zarr(
        tmp, vol, labels, lut=lut, chunks=chunks, n_levels=n_levels,
        progress=lambda: ProgressBar(out=sys.stderr, minimum=1.0)), force=force)
