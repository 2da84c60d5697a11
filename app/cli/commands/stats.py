"""`tagcast stats LABELS` — the statistics table of every object.

``[--image IMAGE] [--lut L] [--csv OUT] [--no-surface] [--force]``.  One row per object: label
value, name (``--lut``, else the names the file carries, else "label V"), voxels, volume in
mL, the mean / SD / min / max of IMAGE inside it (IMAGE must lie on the labels' grid), and the
surface area in mm² (marching cubes on the object's mask; ``--no-surface`` skips it).  The
table goes to stdout; ``--csv OUT`` also writes it as CSV, atomically (checked before the work
starts; an existing file only with ``--force``, and never one of the inputs).  2D labels (a
PNG) get pixels, area in mm² and perimeter in mm instead.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from tagcast.errors import TagcastError


def register(sub) -> None:
    p = sub.add_parser("stats", help="statistics of every object: voxels, mL, intensities, surface",
                       description="One row per object of a label file: voxels, volume (mL), the "
                       "mean/SD/min/max of --image inside it, surface area (mm²).")
    p.add_argument("labels", metavar="LABELS", help="label file (NIfTI, NRRD, .seg.nrrd, DICOM SEG, mask "
                   "folder, …)")
    p.add_argument("--image", metavar="IMAGE", default=None,
                   help="intensity volume on the labels' grid (for mean, SD, min, max)")
    p.add_argument("--lut", metavar="L", default=None,
                   help="object names: a LUT file or a preset (demo, totalseg, …)")
    p.add_argument("--csv", metavar="OUT", default=None, help="also write the table as CSV")
    p.add_argument("--no-surface", action="store_true",
                   help="leave out the surface area (the slowest column)")
    p.add_argument("--force", action="store_true", help="overwrite the CSV file if it exists")
    from tagcast.cli.series_option import add_series_options

    add_series_options(p, image="image", labels="labels", image_name="--image", labels_name="LABELS")
    p.set_defaults(func=run)


def _same_file(a, b) -> bool:
    try:
        return Path(a).expanduser().resolve() == Path(b).expanduser().resolve()
    except OSError:
        return False


def check_csv(args) -> None:
    """The CSV output is writable and is none of the inputs — before any work."""
    if args.csv is None:
        return
    from tagcast.atomic import check_writable

    for name, path in (("LABELS", args.labels), ("--image", args.image)):
        if path is not None and _same_file(args.csv, path):
            raise TagcastError(f"--csv is the {name} input; give another file name", path=args.csv)
    if not str(args.csv).lower().endswith(".csv"):
        raise TagcastError("--csv: give a file name ending in .csv", path=args.csv)
    check_writable(args.csv, force=args.force, what="the --csv file")


def _fmt(x, width: int) -> str:
    if isinstance(x, float):
        return ("" if math.isnan(x) else f"{x:.6g}").rjust(width)
    return str(x).rjust(width)


def table_text(rows, names, ndim: int = 3) -> str:
    """The table as aligned text, one header line then one line per object (2D labels: pixels,
    area in mm², perimeter in mm)."""
    from tagcast.segmentation.editing._stats_csv import cells as row_cells
    from tagcast.segmentation.editing._stats_csv import columns

    head = columns(ndim)
    head.insert(1, "name")
    cells = [[str(r.value), names.get(r.value, ""), *(_fmt(x, 0) for x in row_cells(r, ndim)[1:])]
             for r in rows]
    widths = [max([len(h)] + [len(c[i]) for c in cells]) for i, h in enumerate(head)]
    lines = ["  ".join(h.ljust(w) if i == 1 else h.rjust(w) for i, (h, w) in enumerate(zip(head, widths)))]
    for c in cells:
        lines.append("  ".join(x.ljust(w) if i == 1 else x.rjust(w) for i, (x, w) in enumerate(zip(c, widths))))
    return "\n".join(lines) + "\n"


def run(args) -> int:
    from tagcast import io as tio
    from tagcast.cli.options import names_table, refuse_an_image, refuse_no_objects
    from tagcast.atomic import atomic_write_text
    from tagcast.segmentation import SegmentationError
    from tagcast.model.label_stats import label_stats
    from tagcast.segmentation.editing import stats_csv

    check_csv(args)
    if args.image is not None and _same_file(args.image, args.labels):
        # the label values' own "intensity" statistics: nothing a user meant (exit 0 before)
        raise TagcastError("--image names LABELS itself; give the scan the labels were drawn on "
                           "with --image, or leave --image out", path=args.image)
    vol = tio.load_volume(args.image) if args.image is not None else None
    labels = tio.load_labels(args.labels, like=vol) if vol is not None else tio.load_labels(args.labels)
    if vol is not None and vol.data.ndim != labels.ids.ndim:
        raise TagcastError(f"--image is {vol.data.ndim}D but the labels are {labels.ids.ndim}D; give "
                           "a grey image on the labels' grid", path=args.image)
    for source in (vol, labels):   # what each reader noticed (a SEG's overlap rule, a crop …)
        for warning in ((source.metadata or {}).get("warnings") or []) if source is not None else []:
            sys.stderr.write(f"tagcast: warning: {warning}\n")
    refuse_no_objects(labels, args.labels, "no statistics to give")
    refuse_an_image(labels, args.labels, "LABELS",
                    "give the label file first and the scan with --image")
    lut = names_table(args, labels)
    names = {v: e.name for v, e in lut.entries.items()}
    try:
        rows = label_stats(labels, None if vol is None else vol.data, surface=not args.no_surface)
    except SegmentationError as err:
        raise TagcastError(str(err), path=args.labels) from None
    ndim = labels.ids.ndim
    sys.stdout.write(table_text(rows, names, ndim))
    if args.csv is not None:
        path = atomic_write_text(args.csv, stats_csv(rows, names, ndim), force=args.force)
        sys.stdout.write(f"wrote {path}\n")
    return 0
