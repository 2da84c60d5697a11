"""`tagcast relabel LABELS -o OUT --map OLD:NEW,…` — merge, delete or renumber objects.

``NEW`` 0 deletes an object (its voxels become background); several OLDs to one NEW merge them;
a NEW that is not in the file renumbers the object (it keeps its name).  Every OLD must occur
in the file.  Names and colours (``--lut``, else the file's own) follow the values into a
``.seg.nrrd`` OUT; OUT is written atomically.  The grow seeds of a ``.seg.nrrd`` LABELS (its seed
layer) follow the map too into a ``.seg.nrrd`` OUT: a merged object's seeds grow the object it
went into, a renumbered one's its new value, a deleted one's go (said on its line); any other
OUT format warns that the seeds are left out.
"""

from __future__ import annotations

import sys

from tagcast.errors import TagcastError
from tagcast.wording import count


def register(sub) -> None:
    from tagcast.cli.options import TOTALSEG_NUMBERING_HELP

    p = sub.add_parser("relabel", help="merge, delete or renumber label objects (--map OLD:NEW,…)",
                       description="Change label values: --map 3:1,4:0 merges 3 into 1 and "
                       "deletes 4 (0 is the background).")
    p.add_argument("labels", metavar="LABELS", help="label file (NIfTI, NRRD, .seg.nrrd, …)")
    p.add_argument("-o", "--output", metavar="OUT", required=True, help="labels to write")
    # append: a second --map adds its pairs (it silently replaced the first)
    p.add_argument("--map", required=True, action="append", metavar="OLD:NEW,…",
                   help="comma-separated OLD:NEW pairs (or several --map); NEW 0 deletes, a "
                   "shared NEW merges")
    p.add_argument("--lut", metavar="L", default=None,
                   help="names and colours: a LUT file or a preset (demo, totalseg, …)")
    p.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    p.add_argument("--totalseg-numbering", action="store_true", help=TOTALSEG_NUMBERING_HELP)
    p.set_defaults(func=run)


def run(args) -> int:
    from dataclasses import replace

    import numpy as np
    from tagcast import io as tio
    from tagcast.cli.options import (
        check_dims,
        check_output,
        mask_numbering,
        names_table,
        refuse_an_image,
        refuse_an_input_as_output,
        refuse_no_objects,
        write_result,
    )
    from tagcast.cli import seed_layer
    from tagcast.model import label_edits as le

    mapping = le.parse_map(",".join(args.map))
    if 0 in mapping:
        raise TagcastError(f"--map 0:{mapping[0]}: 0 is the background, not an object; map "
                           "objects only")
    # --force replaces an earlier output, never the input (`relabel X -o X --force` rewrote X)
    refuse_an_input_as_output((("OUT", args.output),), (("LABELS", args.labels), ("--lut", args.lut)))
    kind = check_output(args)
    numbering = mask_numbering(args, kind)
    labels = tio.load_labels(args.labels)
    refuse_an_image(labels, args.labels, "LABELS", "give a label file (a segmentation), not the scan")
    refuse_no_objects(labels, args.labels, "nothing to relabel")
    check_dims(kind, labels, args.output)
    values = [int(v) for v in labels.values[1:]]
    absent = [o for o in mapping if o not in values]
    if absent:
        raise TagcastError(f"--map {absent[0]}:{mapping[absent[0]]}: label {absent[0]} does not occur "
                           f"in the file (present: {', '.join(map(str, values[:12]))}"
                           f"{', …' if len(values) > 12 else ''})", path=args.labels)
    lut = names_table(args, labels)
    seeds = seed_layer.read_seed_layer(args.labels, labels, kind)
    removed = seed_layer.retarget(seeds, mapping)
    data = labels.original().astype(np.int64)
    counts = {v: int(c) for v, c in zip(labels.values, labels.counts())}
    le.relabel(data, mapping)
    out_lut = lut.copy()
    for old in mapping:
        out_lut.entries.pop(old, None)
    for old, new in mapping.items():
        stays = new in values and new not in mapping      # an object that is not moved itself
        if new == 0:
            what = "deleted"
        elif stays:
            what = f"merged into {new} '{lut.entries[new].name}'"
        else:
            what = f"now {new}"
            out_lut.entries.setdefault(new, replace(lut.entries[old], value=new))
        if old in removed:
            what += f"; its {count(removed[old], 'seed voxel')} removed"
        sys.stdout.write(f"{old} '{lut.entries[old].name}' ({count(counts[old], 'voxel')}): {what}\n")
    lut = out_lut
    path = write_result(args, labels, data, lut, numbering, seeds=seeds)
    sys.stdout.write(f"wrote {path}\n")
    return 0
