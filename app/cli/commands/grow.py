"""`tagcast grow IMAGE --seeds SEEDS -o OUT` — grow painted seeds into objects.

Reads IMAGE with ``tagcast.io.load_volume`` and SEEDS (and ``--labels`` / ``--mask``) with
``load_labels`` on IMAGE's grid (another grid is a one-line error), runs
:func:`tagcast.segmentation.grow_from_seeds` and writes the labels atomically with
``write_labels``: NIfTI, NRRD, ``.seg.nrrd`` (names and colours from ``--lut`` or from the
``--labels`` file), MetaImage, a mask folder (``OUT/``: one NIfTI per object, named from the
LUT, as the mask-folder reader reads it), or PNG for a 2D image.  Every path is checked before
the grow.
"""

from __future__ import annotations

import os
import sys

from tagcast.errors import TagcastError
from tagcast.wording import count


def register(sub) -> None:
    # names only: the grow code (scipy, numba kernels) is imported by run(), not by every command
    from tagcast.segmentation.grow_methods import DEFAULT_METHOD, METHOD_HELP, METHODS

    p = sub.add_parser("grow", help="grow painted seeds into objects",
                       description="Grow painted seeds into objects: every non-zero seed value "
                       "is the label of the object it grows; --background names the value "
                       "that marks background (0 in the result).")
    p.add_argument("image", metavar="IMAGE", help="the volume or 2D image to grow on")
    p.add_argument("--seeds", metavar="SEEDS", required=True,
                   help="painted seeds on IMAGE's grid (any label file tagcast reads)")
    p.add_argument("-o", "--output", metavar="OUT", required=True,
                   help="labels to write: .nii.gz/.nii, .nrrd, .seg.nrrd, .mha, a folder name "
                   "ending in / for one NIfTI mask per object (or .png for 2D)")
    p.add_argument("--background", type=int, metavar="V",
                   help="the seed value that marks background; it becomes 0")
    p.add_argument("--labels", metavar="EXISTING", help="existing labels on the same grid: "
                   "voxels of values no seed carries keep their label")
    p.add_argument("--mask", metavar="M", help="labels on the same grid: grow only where it is "
                   "non-zero")
    methods = "; ".join(f"{m}: {METHOD_HELP[m]}" for m in METHODS)
    p.add_argument("--method", choices=METHODS, default=DEFAULT_METHOD, metavar="NAME",
                   help=f"grow method ({methods})")
    p.add_argument("--lut", metavar="L", help="names and colours for a .seg.nrrd output: a "
                   "preset (demo, figure17, totalseg) or a LUT file")
    p.add_argument("--force", action="store_true", help="overwrite an existing OUT")
    from tagcast.cli.options import TOTALSEG_NUMBERING_HELP

    p.add_argument("--totalseg-numbering", action="store_true", help=TOTALSEG_NUMBERING_HELP)
    from tagcast.cli.series_option import add_series_options

    add_series_options(p, image="image", labels="labels", image_name="IMAGE")
    p.set_defaults(func=run)


class _Progress:
    """A live percentage on a terminal, nothing otherwise (the summary line says it is done)."""

    def __init__(self, stream=None):
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def __call__(self, fraction: float) -> None:
        if self.tty:
            self.stream.write(f"\rgrow: {fraction * 100:3.0f}%\x1b[K" + ("\n" if fraction >= 1
                                                                         else ""))
            self.stream.flush()


#: float intensities beyond this magnitude are rescaled before the grow: the grow's costs square
#: intensity differences in float32, which overflow near 1e19 (values ~1e23 grew only the seeds)
MAX_GROW_MAGNITUDE = 1e6


def grow_intensity(data):
    """``data``, or — for a float image with values beyond ±:data:`MAX_GROW_MAGNITUDE` — the same
    image mapped linearly onto 0..1000 (the grow compares intensities relative to each other,
    so a linear map keeps its result)."""
    import numpy as np

    if data.dtype.kind != "f" or not data.size:
        return data
    lo, hi = float(np.min(data)), float(np.max(data))
    if max(abs(lo), abs(hi)) <= MAX_GROW_MAGNITUDE:
        return data
    scale = 1000.0 / (hi - lo) if hi > lo else 0.0
    return ((np.asarray(data, np.float64) - lo) * scale).astype(np.float32)


def _file_values(lv):
    return lv.values[lv.ids]


VIEWER_BACKGROUND_SEED = -1   # the viewer's seed layer marks background seeds so


def _seed_layer(args, seeds_lv):
    """The seeds to grow: a viewer segmentation (.seg.nrrd with the seed layer it saves) gives
    its seed layer — its objects are the last result, not seeds — else the file's values.
    The layer's markers (below the background seed value, :mod:`tagcast.io.seed_codes`) go to
    ``args.cut_markers`` (flat indices, values: written back beside OUT): no seeds, and the grow
    leaves their voxels out — one cut from an object since its Accept stays 0, one added to an
    object since is that object in OUT (every object re-grows here, as the viewer keeps the
    cuts and the additions of the objects it re-grows)."""
    import numpy as np

    args.cut_markers = None
    layer = seeds_lv.metadata.get("seeds")
    if layer is None:
        return _file_values(seeds_lv)
    at = np.flatnonzero(layer < VIEWER_BACKGROUND_SEED)
    if at.size:
        args.cut_markers = (at, layer.reshape(-1)[at].copy())
        layer = layer.copy()
        layer.reshape(-1)[at] = 0
    if not layer.any():   # "the seeds file has no painted voxels" while its objects have some
        raise TagcastError("its seed layer (the viewer's grow seeds) is empty: paint seeds in the "
                           "viewer and save again, or give a label file whose values are the "
                           "seeds", path=args.seeds)
    if args.background is None and (layer == VIEWER_BACKGROUND_SEED).any():
        args.background = VIEWER_BACKGROUND_SEED
    return layer


def _refuse_a_constant_image(path, data, seeds) -> None:
    """A grow follows the image's edges: on an image of one value every method split it at
    random (two symmetric seeds: 3995 voxels to one object, 5 to the other, exit 0)."""
    from tagcast.segmentation.grow import no_edges_reason

    why = no_edges_reason(data.min(), data.max())     # the rule SeedGrower and the viewer use
    if why is not None and not seeds.all():
        raise TagcastError(why, path=path)


def _say_seed_layer(args) -> None:
    """The note that a viewer segmentation's seed layer was grown — said once the grow has run,
    so a refused one is its one error line."""
    sys.stderr.write("tagcast: note: --seeds holds the viewer's seed layer: grew those seeds"
                     f"{' (-1: background)' if args.background == VIEWER_BACKGROUND_SEED else ''}"
                     ", not its objects\n")


def _seeds_kept(seeds, background):
    """The seeds as the viewer keeps them beside a ``.seg.nrrd`` (its seed layer: object values,
    background seeds -1), so the viewer opens OUT with them and a correction re-grows from all of
    them; None when an object's own seed value is -1 (it would read back as background)."""
    import numpy as np

    out = np.asarray(seeds).astype(np.int64, copy=True)
    objects = out != 0
    if background is not None:
        objects &= out != background
        if background != VIEWER_BACKGROUND_SEED and (out[objects] == VIEWER_BACKGROUND_SEED).any():
            return None
        out[out == background] = VIEWER_BACKGROUND_SEED
    elif (out == VIEWER_BACKGROUND_SEED).any():
        return None
    return out


def _with_cut_markers(kept, markers):
    """The seed layer written beside OUT with the cut markers it was read with put back."""
    if kept is not None and markers is not None:
        kept.reshape(-1)[markers[0]] = markers[1]
    return kept


def _load_on_grid(tio, path, vol, what):
    """The labels ``path`` (the option ``what``) on IMAGE's grid, with what their reader noticed
    (a SEG's overlap rule, a cropped .seg.nrrd) printed as stats, view, render and convert
    print it, naming the option: three label files can come in."""
    try:
        labels = tio.load_labels(path, like=vol)
    except TagcastError as err:
        raise TagcastError(f"{what}: {err}") from None
    for warning in (labels.metadata or {}).get("warnings") or []:
        sys.stderr.write(f"tagcast: warning: {what} {path}: {warning}\n")
    return labels


def _same_file(a, b) -> bool:
    try:
        return os.path.samefile(os.path.expanduser(a), os.path.expanduser(b))
    except OSError:   # one is missing: its reader says so
        return False


def run(args) -> int:
    import numpy as np
    import tagcast.segmentation as seg
    from tagcast import io as tio
    from tagcast.io.writers import check_labels_output
    from tagcast.model.labels import labels_from_array

    from tagcast.cli.options import (check_dims, mask_numbering, refuse_an_image,
                                     refuse_an_input_as_output)

    # OUT is checked before any work: never an input nor a folder holding one (a mask folder OUT
    # is replaced whole), then format, folder, permissions, an existing file or folder
    refuse_an_input_as_output((("OUT", args.output),),
                              (("IMAGE", args.image), ("--seeds", args.seeds),
                               ("--labels", args.labels), ("--mask", args.mask), ("--lut", args.lut)))
    if _same_file(args.seeds, args.image):   # the scan grown from itself, one "object" per value
        raise TagcastError("--seeds names IMAGE itself; paint the seeds on their own layer (a "
                           "label file) and give the scan as IMAGE", path=args.seeds)
    kind, out = check_labels_output(args.output, force=args.force)
    numbering = mask_numbering(args, kind)
    out_name = os.path.expanduser(args.output)   # keeps the "/" of a mask folder
    vol = tio.load_volume(args.image)
    if vol.channel_axis is not None:
        raise TagcastError("grow needs a grey image, not colour", path=args.image)
    check_dims(kind, None, out, is_2d=vol.is_2d, what="IMAGE is 2D, so are its labels")
    seeds_lv = _load_on_grid(tio, args.seeds, vol, "--seeds")
    refuse_an_image(seeds_lv, args.seeds, "--seeds",
                    "paint the seeds on their own layer (a label file) and give the scan as IMAGE")
    seeds = _seed_layer(args, seeds_lv)
    if not seeds.any():
        raise TagcastError("the seeds file has no painted voxels (all 0); paint at least one "
                           "object stroke", path=args.seeds)
    _refuse_a_constant_image(args.image, vol.data, seeds)
    existing_lv = _load_on_grid(tio, args.labels, vol, "--labels") if args.labels else None
    mask = None
    if args.mask:
        mask = _load_on_grid(tio, args.mask, vol, "--mask").ids > 0
        if not mask.any():
            raise TagcastError("the mask has no non-zero voxels; nothing to grow into",
                               path=args.mask)
        painted = (seeds != 0) if args.background is None else (seeds != 0) & (seeds != args.background)
        if painted.any() and not (painted & mask).any():   # said before the work, naming the mask
            raise TagcastError(f"none of the object seeds in {args.seeds} lies inside this mask; "
                               "give a mask that covers the seeds, or paint seeds inside it",
                               path=args.mask)
    back = barrier = None
    if args.cut_markers is not None:       # voxels cut / added since an Accept
        from tagcast.io.seed_codes import grow_barrier, grow_records
        from tagcast.segmentation.grow import BARRIER_METHODS

        # added voxels stay out of the grow (put back after); cut ones are barred for their
        # object alone, or kept out too where the method cannot bar one object
        barred = args.method in BARRIER_METHODS
        layer = _with_cut_markers(np.zeros_like(seeds), args.cut_markers)
        _, kept_out, back = grow_records(layer, cuts_barred=barred)
        barrier = grow_barrier(layer) if barred else None
        if kept_out is not None:
            mask = kept_out if mask is None else mask & kept_out
    lut = None
    if args.lut:
        from tagcast.model.lut_files import load_lut_arg

        lut = load_lut_arg(args.lut, np.unique(seeds))
    elif existing_lv is not None and existing_lv.metadata.get("lut") is not None:
        lut = existing_lv.metadata.get("lut")
    else:   # the seeds' own names (a .seg.nrrd or a mask folder): the objects keep the seed values
        lut = seeds_lv.metadata.get("lut")
    if numbering == "totalseg":   # the objects' names decide: checked before the work
        from tagcast.io.mask_folder import check_numbering, mask_file_names

        grown = [int(v) for v in np.unique(seeds) if v and v != args.background]
        check_numbering(numbering, mask_file_names(grown, lut), out)
    for w in vol.metadata.get("warnings", []):
        sys.stderr.write(f"tagcast: warning: {w}\n")
    from tagcast.cli.compile_notice import grow_kernels, say_if_compiling

    say_if_compiling(grow_kernels(args.method), command="grow",  # a first run waits
                     what="the seed grower's", terminal_only=True)
    try:
        result = seg.grow_from_seeds(
            grow_intensity(vol.data), seeds, background=args.background, mask=mask,
            labels=_file_values(existing_lv) if existing_lv is not None else None,
            spacing=vol.spacing, method=args.method, progress=_Progress(), barrier=barrier)
    except seg.SegmentationError as err:
        raise TagcastError(str(err), path=args.seeds) from None
    if back is not None:                   # a voxel added to V since its Accept is V again
        from tagcast.io.seed_codes import put_back

        result = put_back(result.astype(np.result_type(result.dtype, seeds.dtype), copy=False),
                          back)
    if seeds_lv.metadata.get("seeds") is not None:
        _say_seed_layer(args)

    lv = labels_from_array(result, affine=vol.affine, spacing=vol.spacing,
                           metadata={"source": f"tagcast grow ({args.method})",
                                     "source_grid": vol.metadata.get("source_grid")})
    written = tio.write_labels(lv, out_name, force=args.force, lut=lut, mask_numbering=numbering,
                               seeds=_with_cut_markers(_seeds_kept(seeds, args.background),
                                                       args.cut_markers)
                               if kind == "seg-nrrd" else None)
    values, counts = np.unique(result[result != 0], return_counts=True)
    print(f"{written}: {count(len(values), 'object')} grown from the seeds ({args.method})")
    for v, c in list(zip(values, counts))[:20]:
        print(f"  value {int(v):5d}: {count(int(c), 'voxel', spec='9d')}")
    if len(values) > 20:
        print(f"  … {len(values) - 20} more")
    return 0
