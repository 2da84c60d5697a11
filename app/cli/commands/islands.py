"""`tagcast islands LABELS -o OUT` — split objects into their connected pieces.

``[--min-voxels N] [--connectivity 6|26] [--value V] [--lut L] [--force]``.  For each object
(or only ``--value V``) the largest piece keeps its value, each further piece of at least N
voxels gets a new value above the file's maximum, named "NAME 2", "NAME 3"… ("NAME piece 2"
when NAME ends in a digit, as "label 4" does; names from
``--lut``, else from the file — a ``.seg.nrrd`` carries them — else "label V"), and pieces
under N voxels become 0.  OUT is written atomically in any label format ``tagcast.io``
writes; a ``.seg.nrrd`` keeps the names and colours.  One line per object goes to stdout.

A ``.seg.nrrd`` LABELS with grow seeds (its seed layer) keeps them in a ``.seg.nrrd`` OUT: seeds
lying on a new piece are now that piece's, seeds of an object removed whole (every piece under
N voxels) go, said on its line; any other OUT format warns that the seeds are left out.
"""

from __future__ import annotations

import sys

from tagcast.cli.options import (
    check_dims,
    check_output,
    names_table,
    refuse_an_image,
    refuse_an_input_as_output,
    refuse_no_objects,
    write_result,
)
from tagcast.errors import TagcastError
from tagcast.wording import count


def register(sub) -> None:
    p = sub.add_parser("islands", help="split label objects into connected pieces; drop small ones",
                       description="Split each object of a label file into its connected pieces: "
                       "the largest keeps the value, each further piece of at least --min-voxels "
                       "voxels gets a new value above the file's maximum (named 'NAME 2', "
                       "'NAME 3', ...; 'NAME piece 2' when NAME ends in a digit), smaller "
                       "pieces become 0.")
    p.add_argument("labels", metavar="LABELS", help="label file (NIfTI, NRRD, .seg.nrrd, …)")
    p.add_argument("-o", "--output", metavar="OUT", required=True, help="labels to write")
    p.add_argument("--min-voxels", type=_count, default=0, metavar="N",
                   help="pieces with fewer voxels become 0 (default 0: keep every piece)")
    p.add_argument("--connectivity", type=int, choices=(6, 26), default=26,
                   help="6: pieces touch by faces; 26: also by edges and corners (default 26, "
                        "the neighbourhood grow from seeds uses)")
    p.add_argument("--value", type=int, metavar="V", default=None,
                   help="only split this object (default: every object)")
    p.add_argument("--lut", metavar="L", default=None,
                   help="names and colours: a LUT file or a preset (demo, totalseg, …)")
    p.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    p.set_defaults(func=run)


def _count(text: str) -> int:
    import argparse

    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number of voxels, got {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"expected 0 or more voxels, got {n}")
    return n


def object_boxes(labels) -> dict:
    """``{label value: bounding box (tuple of slices)}`` of every object, in one pass over the
    compact IDs (``scipy.ndimage.find_objects``)."""
    import numpy as np
    from scipy import ndimage as ndi

    found = ndi.find_objects(np.asarray(labels.ids))
    return {int(labels.values[c]): box for c, box in enumerate(found, start=1)
            if box is not None and c < len(labels.values)}


def _object_line(v, name, sizes, made, lut, min_voxels) -> str:
    """One object's line: ``"5 'liver': 3 pieces, largest 900 voxels; new: 7 'liver 2' (12
    voxels); 1 piece under 5 voxels removed (3 voxels)"``."""
    dropped = sizes[sizes < min_voxels]
    line = (f"{v} '{name}': {count(len(sizes), 'piece')}, largest "
            f"{count(int(sizes[0]) if len(sizes) else 0, 'voxel')}")
    if made:
        line += "; new: " + ", ".join(f"{nv} '{lut.entries[nv].name}' ({count(c, 'voxel')})"
                                      for nv, c in made)
    if len(dropped):
        line += (f"; {count(len(dropped), 'piece')} under {count(min_voxels, 'voxel')} removed "
                 f"({count(int(dropped.sum()), 'voxel')})")
    return line


def run(args) -> int:
    from dataclasses import replace

    import numpy as np
    from tagcast import io as tio
    from tagcast.cli import seed_layer
    from tagcast.model import label_edits as le

    # --force replaces an earlier output, never the input (`islands X -o X --force` rewrote X)
    refuse_an_input_as_output((("OUT", args.output),), (("LABELS", args.labels), ("--lut", args.lut)))
    kind = check_output(args)
    labels = tio.load_labels(args.labels)
    refuse_an_image(labels, args.labels, "LABELS", "give a label file (a segmentation), not the scan")
    refuse_no_objects(labels, args.labels, "nothing to split")
    check_dims(kind, labels, args.output)
    values = [int(v) for v in labels.values[1:]]
    if args.value is not None and args.value not in values:
        raise TagcastError(f"--value {args.value}: no such label in the file (present: "
                           f"{', '.join(map(str, values[:12]))}{', …' if len(values) > 12 else ''})",
                           path=args.labels)
    if args.value == 0:
        raise TagcastError("--value 0 is the background; give an object's label value")
    lut = names_table(args, labels)
    seeds = seed_layer.read_seed_layer(args.labels, labels, kind)
    data = labels.original().astype(np.int64)
    top = max(values + [0])
    pieces, gone, lines = {}, set(), []
    boxes = object_boxes(labels)
    for v in ([args.value] if args.value is not None else values):
        base = lut.entries[v]
        # each object is split inside its own bounding box (one pass found them all): the work
        # grows with the voxels, not voxels × objects
        part = data[boxes[v]] if v in boxes else data[:0]
        found = le.islands(part, v, connectivity=args.connectivity)
        sizes = found[2]
        n_new = int(np.sum(sizes[1:] >= args.min_voxels))
        news = list(range(top + 1, top + 1 + n_new))
        top += n_new
        _, made = le.split_islands(part, v, news, min_voxels=args.min_voxels,
                                   connectivity=args.connectivity, found=found)
        for n, (nv, _) in enumerate(made, start=2):     # the viewer's new-row colours
            lut.add_missing([*lut.entries, nv])
            lut.entries[nv] = replace(lut.entries[nv], name=le.piece_name(base.name, n))
        pieces[v] = [nv for nv, _ in made]
        if len(sizes) and sizes[0] < args.min_voxels:     # every piece removed
            gone.add(v)
        lines.append((v, _object_line(v, base.name, sizes, made, lut, args.min_voxels)))
    removed = seed_layer.follow_pieces(seeds, data, pieces, gone)
    for v, line in lines:
        seeds_gone = f"; its {count(removed[v], 'seed voxel')} removed" if v in removed else ""
        sys.stdout.write(f"{line}{seeds_gone}\n")
    path = write_result(args, labels, data, lut, seeds=seeds)
    sys.stdout.write(f"wrote {path}\n")
    return 0
