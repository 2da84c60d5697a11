"""What to draw, from plain options: the one place ``tagcast render`` and :func:`tagcast.render`
turn their options into a volume, labels, LUT, render settings and camera — so the CLI and the
Python API give the same picture for the same options.

Everything here speaks the label file's own values (or object names the LUT knows), never
compact IDs.  No GL.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable

import numpy as np

from tagcast.errors import TagcastError
from tagcast.model.camera import OrbitCamera
from tagcast.model.labels import LabelVolume, labels_from_array
from tagcast.model.lut import OBJECT_MODES, LookupTable
from tagcast.model.render_settings import RenderSettings, ct_transfer_function
from tagcast.model.volume import Volume

VIEWS = ("anterior", "posterior", "left", "right", "superior", "inferior")


def as_volume(volume, *, spacing=None) -> Volume:
    """A :class:`Volume` as it is, or a 3D numpy array on a grid of ``spacing`` mm (default 1)."""
    if isinstance(volume, Volume):
        if spacing is not None:
            raise TagcastError("spacing= is for numpy arrays; a Volume carries its own spacing")
        return volume
    arr = np.asarray(volume)
    if arr.ndim != 3 or arr.dtype.kind not in "iuf":
        raise TagcastError(f"volume: expected a Volume or a 3D numeric array, got shape {arr.shape} "
                           f"dtype {arr.dtype}")
    sp = (1.0, 1.0, 1.0) if spacing is None else tuple(float(s) for s in spacing)
    if len(sp) != 3 or not all(math.isfinite(s) and s > 0 for s in sp):
        raise TagcastError(f"spacing={spacing!r}: expected three positive numbers (mm)")
    return Volume(data=arr, spacing=sp, affine=np.diag([*sp, 1.0]), path=None)


def as_labels(labels, volume: Volume) -> LabelVolume | None:
    """A :class:`LabelVolume`, an integer array on the volume's grid (file values), or None."""
    if labels is None or isinstance(labels, LabelVolume):
        if labels is not None and tuple(labels.ids.shape) != tuple(volume.data.shape[:3]):
            raise TagcastError(f"labels of shape {labels.ids.shape} are not on the volume's grid "
                               f"{volume.data.shape[:3]}")
        return labels
    arr = np.asarray(labels)
    if arr.shape != tuple(volume.data.shape[:3]):
        raise TagcastError(f"labels of shape {arr.shape} are not on the volume's grid {volume.data.shape[:3]}")
    if arr.dtype.kind not in "biu":
        raise TagcastError(f"labels: expected integer label values, got dtype {arr.dtype}")
    return labels_from_array(arr, affine=volume.affine, spacing=volume.spacing)


def scene_lut(labels: LabelVolume | None, lut=None) -> LookupTable:
    """The LUT for ``labels``: ``lut`` (a LookupTable, a preset name or a LUT file), else the
    names and colours the label file carried, else default colours; with a default entry for
    every object the LUT does not name."""
    if labels is None:
        return LookupTable()
    if lut is None:
        lut = LookupTable.for_labels(labels)  # the names/colours a .seg.nrrd or mask folder carried
    elif not isinstance(lut, LookupTable):
        from tagcast.model.lut_files import load_lut_arg

        lut = load_lut_arg(str(lut), labels)     # the labels: `totalseg` picks the CT or MR names
    lut.add_missing(labels.values)     # beside named rows: the viewer's new-row colours
    return lut


def resolve_objects(items: Iterable, labels: LabelVolume, lut: LookupTable, what: str) -> list[int]:
    """Label values from values or object names (as the LUT names them); errors say which."""
    names = {e.name.lower(): v for v, e in lut.entries.items() if e.name}
    out = []
    for item in items:
        if isinstance(item, str) and not item.strip().lstrip("-").isdigit():
            key = item.strip().lower()
            if key not in names:
                near = sorted(n for n in names if key in n)[:5]
                hint = f"; names containing it: {', '.join(near)}" if near else ""
                raise TagcastError(f"{what} {item!r}: no object of that name{hint}")
            value = names[key]
        else:
            try:
                value = int(item)
            except (TypeError, ValueError, OverflowError):
                raise TagcastError(f"{what} {item!r}: expected a label value or an object name") from None
        if value == 0:
            raise TagcastError(f"{what} {item!r}: 0 is the anonymous background, not an object")
        labels.compact_of(value)  # a clean error naming the absent value
        out.append(value)
    if not out:
        raise TagcastError(f"{what}: give at least one label value or object name")
    return out


def apply_focus(lut: LookupTable, labels: LabelVolume | None, focus=None, object_modes=None, *,
                prefix: str = "") -> None:
    """Show only ``focus`` (values or names) and set per-object modes ``{value or name: mode}``.

    ``prefix`` goes before the option names in errors (``--`` on the command line)."""
    if (focus is not None or object_modes) and labels is None:
        raise TagcastError(f"{prefix}focus and {prefix}object-mode need labels")
    if focus is not None:
        lut.set_focus(resolve_objects(focus, labels, lut, f"{prefix}focus"))
    for key, mode in (object_modes or {}).items():
        if mode not in OBJECT_MODES:
            raise TagcastError(f"{prefix}object-mode {key}={mode!r}: use one of {', '.join(OBJECT_MODES)}")
        (value,) = resolve_objects([key], labels, lut, f"{prefix}object-mode")
        lut.update(value, mode=mode)


#: A one-picture render computes the membership normals in the shader (no normals texture, no
#: start-up pass) when the volume has more voxels than this many times the picture's pixels: on
#: llvmpipe the pass costs ~12 ns a voxel and the shader's computation ~3-4.5 µs a lit pixel
#: (docs/performance.md, issue 19 item 3), so it pays from ~100-150 voxels a pixel at 30 % lit.
COMPUTED_NORMALS_VOXELS_PER_PIXEL = 100


def budgets_normals_texture(settings, has_labels: bool) -> bool:
    """Whether a picture with ``settings`` needs the stored membership-normals texture (so the
    GPU budget must hold its 2 bytes a voxel): shaded objects with ``normals_from`` =
    ``membership``; computed normals and unshaded or baseline pictures build none."""
    return (has_labels and settings.shading and settings.mode != "baseline"
            and settings.normals_from == "membership")


def normals_for_one_picture(shape, size) -> str:
    """``normals_from`` for a render that draws one picture of ``size`` (w, h) from a volume of
    ``shape``: ``membership_computed`` for big volumes (see :data:`COMPUTED_NORMALS_VOXELS_PER_PIXEL`),
    else ``membership`` (the stored texture)."""
    voxels = 1
    for n in shape:
        voxels *= int(n)
    pixels = int(size[0]) * int(size[1])
    return "membership_computed" if voxels > COMPUTED_NORMALS_VOXELS_PER_PIXEL * pixels else "membership"


def scene_settings(volume: Volume, labels: LabelVolume | None, *, mode: str = "snap",
                   shading: bool = True, step: float = 1.0, skip: bool = True,
                   context: bool = False, background=None, tf=None, cost_view: bool = False,
                   normals_from: str = "membership",
                   warn: Callable[[str], None] | None = None) -> RenderSettings:
    """Render settings.  Without labels only ``baseline`` exists (``warn`` is told); ``tf`` is
    points, a preset name or a JSON file; CT in HU defaults to the CT transfer function."""
    if labels is None and mode != "baseline":
        if warn is not None:
            warn("no labels given; rendering in baseline mode")
        mode = "baseline"
    if tf is None:
        is_ct = str(volume.metadata.get("units", "")).upper() == "HU"
        points = ct_transfer_function() if is_ct else None
    elif isinstance(tf, str):
        from tagcast.model.transfer_functions import tf_arg

        points = tf_arg(tf, volume)
    else:
        points = tf
    kw = {} if background is None else {"background": tuple(background) + (1.0,) * (4 - len(background))}
    return RenderSettings(mode=mode, step=step, shading=bool(shading), skip=bool(skip),
                          context=bool(context), cost_view=bool(cost_view),
                          transfer_function=points, normals_from=normals_from, **kw)


def scene_camera(volume: Volume, *, view: str | None = None, azimuth: float | None = None,
                 elevation: float | None = None, zoom: float | None = None,
                 prefix: str = "") -> OrbitCamera:
    """The camera framing the volume, from a standard view and/or angles in degrees
    (``prefix`` goes before the option names in errors)."""
    cam = OrbitCamera.framing(volume.affine, volume.data.shape)
    if view is not None:
        if view not in VIEWS:
            raise TagcastError(f"{prefix}view {view!r}: use one of {', '.join(VIEWS)}")
        cam.set_view(view)
    if azimuth is not None:
        if not -1e6 <= float(azimuth) <= 1e6:  # also refuses inf and nan
            raise TagcastError(f"{prefix}azimuth {azimuth}: give a finite number of degrees")
        cam.azimuth = (float(azimuth) + 180.0) % 360.0 - 180.0
    if elevation is not None:
        if not -90 <= float(elevation) <= 90:
            raise TagcastError(f"{prefix}elevation {elevation}: must be in -90..90")
        cam.elevation = float(elevation)
    if zoom is not None:
        if not 0.05 <= float(zoom) <= 50:
            raise TagcastError(f"{prefix}zoom {zoom}: must be in 0.05..50")
        cam.zoom = float(zoom)
    return cam
