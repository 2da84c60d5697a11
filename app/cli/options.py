"""Helpers the sub-commands share: option parsing (sizes, label values, object modes,
colours), the labels output (its check before the work, the names table, the write), the
progress line, and framing the camera on objects.

Each sub-command (``tagcast.cli.commands.<name>``) imports what it needs from here; no command
imports another command's helpers.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from tagcast.errors import TagcastError


# ---- option values ------------------------------------------------------------------------------
# ---- option parsing (pure; unit-tested through the CLI) ---------------------------------------
def parse_size(text: str, *, minimum: int = 1) -> tuple[int, int]:
    """``--size WxH`` (``render``: any picture from 1×1; ``view``: a window from 64×64)."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise TagcastError(f"--size {text!r}: expected WxH, e.g. 512x512") from None
    if not (minimum <= w <= 16384 and minimum <= h <= 16384):
        raise TagcastError(f"--size {text!r}: width and height must be {minimum}..16384")
    return w, h


def parse_values(text: str, option: str) -> list[int | str]:
    """Comma-separated label values or object names (``1,5,7`` or ``kidney_left,kidney_right``)."""
    vals = [v.strip() for v in text.split(",") if v.strip()]
    if not vals:
        raise TagcastError(f"{option}: give at least one label value or object name, e.g. 1,5,7")
    return [_value(v, option) if v.lstrip("-").isdigit() else v for v in vals]


def _value(text: str, option: str) -> int:
    """A label value from the command line: at most 19 digits (int64; also clear of Python's
    4,300-digit int() limit)."""
    if len(text.lstrip("-")) > 19 or not -2 ** 63 <= int(text) < 2 ** 63:
        raise TagcastError(f"{option}: {text[:24]}… is not a label value (at most 19 digits)")
    return int(text)


def parse_object_modes(items: list[str]) -> dict[int | str, str]:
    """``--object-mode 5=iso,liver=mip`` (repeatable): {label value or object name: mode}."""
    from tagcast.model.lut import OBJECT_MODES

    out = {}
    for item in items:
        for part in item.split(","):
            if not part.strip():
                continue
            key, sep, mode = (x.strip() for x in part.partition("="))
            if not sep or not key or mode not in OBJECT_MODES:
                raise TagcastError(f"--object-mode {part!r}: expected VALUE=MODE (or NAME=MODE) with "
                                   f"MODE one of {', '.join(OBJECT_MODES)}, e.g. 5=iso")
            out[_value(key, "--object-mode") if key.lstrip("-").isdigit() else key] = mode
    if items and not out:
        raise TagcastError(f"--object-mode {','.join(items)!r}: no VALUE=MODE in it, e.g. 5=iso")
    return out


def parse_background(text: str) -> tuple[float, float, float, float]:
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        vals = []
    if len(vals) not in (3, 4) or not all(0 <= v < float("inf") for v in vals):
        raise TagcastError(f"--background {text!r}: expected R,G,B as 0..1 floats or 0..255 integers")
    if any(v > 1 for v in vals):
        if not all(v == int(v) for v in vals):  # 0.5,0.5,0.5,2: which scale is meant?
            raise TagcastError(f"--background {text!r}: give all components as 0..1 floats or all "
                               "as 0..255 integers, not a mix")
        vals = [v / 255.0 for v in vals]
    if any(v > 1 for v in vals):
        raise TagcastError(f"--background {text!r}: components must be at most 255")
    return tuple(vals + [1.0] * (4 - len(vals)))  # type: ignore[return-value]


def frame_on_objects(cam, vol, labels, values) -> None:
    """Aim ``cam`` at the bounding box of the objects ``values`` (file label values) and set its
    distance so that the box fills the view (the angles and zoom stay as given)."""
    import numpy as np

    from tagcast.model.camera import OrbitCamera
    from tagcast.model.measure import object_bounds

    box = object_bounds(labels, values) if values else None
    if box is None:
        raise TagcastError("--frame-focus: the focused objects have no voxels to frame")
    lo, hi = box
    shift = np.eye(4)
    shift[:3, 3] = lo
    framed = OrbitCamera.framing(np.asarray(vol.affine, float) @ shift, hi - lo + 1)
    cam.target, cam.radius = framed.target, framed.radius


# ---- the labels output --------------------------------------------------------------------------
TOTALSEG_NUMBERING_HELP = ("for a mask folder OUT/: leave the values to TotalSegmentator's "
                           "class IDs (liver 5, spleen 1, …), as its own folders are read, "
                           "instead of keeping the labels' values in the masks; every object "
                           "must be named as a TotalSegmentator class")


def mask_numbering(args, kind: str) -> str:
    """``"totalseg"`` with ``--totalseg-numbering`` (refused unless OUT is a mask folder), else
    ``"file"``: a mask folder keeps the labels' own values."""
    if not getattr(args, "totalseg_numbering", False):
        return "file"
    if kind != "mask-folder":
        raise TagcastError("--totalseg-numbering is for a mask folder; end OUT with / to write "
                           "one mask per object", path=args.output)
    return "totalseg"


def check_output(args) -> str:
    """The output's format from its name, and that it can be written — before any work (a mask
    folder too: named with a trailing ``/``, holding nothing but masks unless ``--force``)."""
    from tagcast.io.writers import check_labels_output

    kind, _ = check_labels_output(args.output, force=args.force)
    return kind


def check_dims(kind: str, labels, path, *, is_2d: bool | None = None,
               what: str = "these labels are 2D") -> None:
    """2D labels go to PNG, 3D labels anywhere but PNG (said before the work starts).
    ``is_2d`` (with ``labels`` None): the labels a command is about to make, e.g. from a 2D
    input; ``what`` names what is 2D."""
    two_d = labels.ids.ndim == 2 if is_2d is None else bool(is_2d)
    if two_d and kind != "png":
        raise TagcastError(f"{what}: they are written as PNG; use a .png name", path=path)
    if not two_d and kind == "png":
        raise TagcastError("PNG holds 2D labels only; use .nii.gz, .nrrd or .seg.nrrd for 3D "
                           "labels", path=path)


def refuse_an_input_as_output(outputs, inputs) -> None:
    """An output (``(option, path)`` pairs) naming one of the inputs (``(name, path)``), or a
    folder holding one (a mask folder or an OME-Zarr OUT is replaced whole), refused before any
    work: ``--force`` means "replace an earlier output", never the scan itself."""
    def resolved(p):
        return Path(os.path.expanduser(str(p))).resolve()

    for opt, out in outputs:
        if not out:
            continue
        for name, given in inputs:
            if not given or not os.path.exists(os.path.expanduser(str(given))):
                continue
            src, dst = resolved(given), resolved(out)
            if src == dst:
                raise TagcastError(f"{opt} names an input ({name}); give {opt} another "
                                   "name (--force replaces earlier outputs, never an input)", path=out)
            if dst in src.parents:
                raise TagcastError(f"{opt} holds an input ({name}: {given}); give {opt} another "
                                   "name (--force replaces earlier outputs, never an input)", path=out)


def check_json_name(option: str, path) -> None:
    """A JSON output (``segment --report``, ``view --stats``) must be named ``.json``, refused
    before any work: ``x.qqq`` held JSON bytes under a name nothing opens as JSON.  Both hold
    nested records (per-phase reports, per-frame lists beside the brick cache's state), so a CSV
    would not hold them and is refused too."""
    if path and not str(path).lower().endswith(".json"):
        raise TagcastError(f"{option} writes JSON; give a name ending in .json", path=path)


def refuse_no_objects(labels, path, nothing: str) -> None:
    """Labels with no object (every voxel 0): said, not worked on (``nothing``: "nothing to
    split", ...) — a copy of an empty map written with no line said nothing at all."""
    if len(labels.values) < 2:
        raise TagcastError(f"the labels hold no object (every voxel is 0): {nothing}", path=path)


IMAGE_LIKE_VALUES = 256   # more distinct values than this, some negative: a scan, not labels


def refuse_an_image(labels, path, what: str, fix: str) -> None:
    """A scan given where labels go (arguments swapped: HU values below 0, hundreds of them)
    would make one "object" per intensity; label maps, instances included, are non-negative."""
    values = labels.values
    if len(values) > IMAGE_LIKE_VALUES and int(values.min()) < 0:
        raise TagcastError(f"{what} looks like an image, not labels ({len(values)} distinct "
                           f"values from {int(values.min())}): {fix}", path=path)


def names_table(args, labels):
    """The LUT giving the objects' names: ``--lut``, else the file's own, else defaults."""
    from tagcast.model.lut import LookupTable

    values = [int(v) for v in labels.values[1:]]
    if args.lut:
        from tagcast.model.lut_files import load_lut_arg

        lut = load_lut_arg(args.lut, labels)
        for warning in lut.warnings:
            sys.stderr.write(f"tagcast: warning: {warning}\n")
    else:
        lut = labels.metadata.get("lut") or LookupTable()
        lut = lut.copy()
    lut.add_missing(values)    # beside named rows: the viewer's new-row colours
    return lut


def write_result(args, labels, data, lut, numbering: str = "file", seeds=None):
    """Write ``data`` (file values) on the grid of ``labels`` atomically; returns the path
    (``numbering``: a mask folder's, see :func:`mask_numbering`; ``seeds``: a seed layer on
    that grid, kept by a ``.seg.nrrd``, see :mod:`tagcast.cli.seed_layer`)."""
    from tagcast import io as tio
    from tagcast.model.labels import labels_from_array

    meta = {k: v for k, v in labels.metadata.items() if k not in ("lut", "segments", "source_dtype")}
    out = labels_from_array(data, affine=labels.affine, spacing=labels.spacing, metadata=meta)
    return tio.write_labels(out, args.output, force=args.force, lut=lut, mask_numbering=numbering,
                            seeds=seeds)


# ---- progress ------------------------------------------------------------------------------------
class PhaseProgress:
    """Phase progress on stderr: a live line on a TTY, one line per finished phase otherwise."""

    def __init__(self, stream=None):
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.last = None

    def __call__(self, phase: str, fraction: float) -> None:
        if self.tty:
            self.stream.write(f"\rsegment: {phase:<10s} {fraction * 100:3.0f}%\x1b[K")
            if fraction >= 1.0:
                self.stream.write("\n" if phase == "objects" else "")
            self.stream.flush()
        elif fraction >= 1.0 and phase != self.last:
            self.last = phase
            self.stream.write(f"segment: {phase} done\n")
            self.stream.flush()
