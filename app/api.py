"""tagcast's Python API, for notebooks and test suites (re-exported as ``tagcast.<name>``).

>>> import numpy as np, tagcast
>>> ct = np.zeros((32, 32, 32), np.int16); ct[8:24, 8:24, 8:24] = 300
>>> seg = np.zeros(ct.shape, np.uint8); seg[8:16, 8:24, 8:24] = 1; seg[16:24, 8:24, 8:24] = 2
>>> img = tagcast.render(ct, seg, spacing=(1, 1, 1), focus=[2], size=(64, 48))   # doctest: +SKIP
>>> img.shape, img.dtype                                                            # doctest: +SKIP
((48, 64, 4), dtype('uint8'))

Everything speaks label *values* (the numbers in the label file) or object names, never the
compact IDs the GPU uses; arrays are accepted wherever a :class:`~tagcast.model.volume.Volume`
is (with ``spacing=`` in mm).  ``render`` gives the same picture as ``tagcast render`` with the
same options — both go through :mod:`tagcast.model.scene` — and reuses one headless EGL context.
The label-editing tools (:func:`grow`, :func:`fill_between_slices`, :func:`threshold`,
:func:`scissors`, :func:`smooth`, :func:`margin`, :func:`hollow`, :func:`logical`,
:func:`object_stats`) live in :mod:`tagcast.api_edit`.  Arguments of the wrong type raise
:class:`~tagcast.errors.TagcastError` with a one-line message, never a bare TypeError.
"""

from __future__ import annotations

import numpy as np

from tagcast.api_edit import (  # noqa: F401 - re-exported
    fill_between_slices,
    grow,
    hollow,
    logical,
    margin,
    object_stats,
    refuse_another_grid,
    scissors,
    smooth,
    threshold,
)
from tagcast.api_args import (
    check_load_labels,
    check_load_lut,
    check_path,
    check_render,
    check_segment,
    check_view,
)
from tagcast.model import scene


def load_volume(path, *, series_uid: str | None = None):
    """Read a volume (NIfTI, NRRD, DICOM folder, TIFF stack, NumPy, …) in canonical RAS+ order.

    Returns a :class:`~tagcast.model.volume.Volume`; bad files raise
    :class:`~tagcast.errors.TagcastError` with a one-line reason."""
    from tagcast.io import load_volume as _load

    check_path(path, "load_volume")
    return _load(path, series_uid=series_uid)


def load_labels(path, *, like=None):
    """Read a label volume; with ``like=volume`` it must lie on that volume's grid.

    Returns a :class:`~tagcast.model.labels.LabelVolume` (file values in ``.values``)."""
    from tagcast.io import load_labels as _load

    check_path(path, "load_labels")
    check_load_labels(like)
    return _load(path, like=like)


def load_lut(path_or_preset, values=None):
    """A lookup table from a file (tagcast JSON, Slicer ``.ctbl``/``.txt``, ITK-SNAP ``.label``)
    or a preset name (``demo``, ``figure17``, ``totalseg``; ``values`` limits the preset)."""
    from tagcast.model.lut_files import load_lut_arg

    check_path(path_or_preset, "load_lut")
    return load_lut_arg(str(path_or_preset), check_load_lut(values))


def segment(volume_or_array, *, k: int = 5, params=None, spacing=None, progress=None, cancel=None,
            engine: str = "memory", **dask_options):
    """The paper's automatic segmentation (:func:`tagcast.segmentation.segment`) on a Volume or
    an array; ``params`` is a :class:`~tagcast.segmentation.SegmentParams`, a dict of its
    fields, or None.  Returns the backend's ``SegmentResult`` (``.labels``, ``.objects``,
    ``.report``).

    ``engine="dask"`` runs it chunk by chunk on a dask.distributed cluster (docs/scale.md;
    ``tagcast[dask]``): ``volume_or_array`` may then also be a file path (read chunk by chunk),
    and ``dask_options`` are ``scheduler`` (address; default a LocalCluster), ``workers``,
    ``threads_per_worker``, ``memory_limit``, ``chunks``, ``output`` (a path to write the
    labels to, e.g. an ``.ome.zarr``), ``force``, ``scratch``; the result gains ``.engine``
    (how it ran)."""
    if engine == "dask":
        from tagcast.dask_engine import segment_api

        return segment_api(volume_or_array, k=k, params=params, spacing=spacing,
                           progress=progress, cancel=cancel, **dask_options)
    if engine != "memory" or dask_options:
        from tagcast.errors import TagcastError

        raise TagcastError(f"segment: engine must be 'memory' or 'dask' (got {engine!r}); "
                           f"{', '.join(dask_options) or 'no'} option(s) need engine='dask'")
    from tagcast import segmentation
    from tagcast.errors import TagcastError
    from tagcast.model.volume import Volume

    params = check_segment(volume_or_array, params)
    if isinstance(volume_or_array, Volume):
        data, spacing = volume_or_array.data, spacing or volume_or_array.spacing
    else:
        data = np.asarray(volume_or_array)
    try:
        return segmentation.segment(data, k=k, params=params, spacing=spacing, progress=progress,
                                    cancel=cancel)
    except segmentation.SegmentationError as err:
        raise TagcastError(f"segmentation failed: {err}") from None


def render(volume, labels=None, *, lut=None, mode: str = "snap", focus=None, object_modes=None,
           shading: bool = True, view: str | None = None, azimuth: float | None = None,
           elevation: float | None = None, zoom: float = 1.0, size=(512, 512), tf=None,
           context: bool = False, background=None, spacing=None, step: float = 1.0,
           skip: bool = True) -> np.ndarray:
    """Render one frame headlessly (EGL) and return it as an (H, W, 4) uint8 RGBA array, row 0
    at the top — the picture ``tagcast render`` writes for the same options.

    Parameters
    ----------
    volume : Volume or ndarray
        A loaded volume, or a 3D array on a grid of ``spacing`` mm (default 1 mm).
    labels : LabelVolume, integer ndarray or None
        Object labels on the volume's grid (file values); None renders ``baseline`` only.
    lut : LookupTable, str or None
        A table, a LUT file or a preset name (``demo``, ``figure17``, ``totalseg``).
    mode : {"snap", "membership", "nearest", "rgba", "baseline"}
    focus : iterable of int or str, optional
        Label values or object names to show; the others are hidden.
    object_modes : dict, optional
        ``{value or name: "dvr" | "mip" | "iso" | "contour"}``.
    view : str, optional
        ``anterior``, ``posterior``, ``left``, ``right``, ``superior`` or ``inferior``.
    azimuth, elevation, zoom : float, optional
        Degrees (0 = anterior, 90 = from above); zoom 1 frames the whole volume.
    size : (width, height)
    tf : points, str or None
        The baseline/context transfer function: ``[(value, r, g, b, a), …]``, a preset name
        (``grey``, ``ct``, ``bone``, ``soft-tissue``, ``lung``) or a JSON file.
    context : bool
        Draw anonymous and hidden voxels faintly through ``tf``.
    background : (r, g, b[, a]) in 0..1, optional
    """
    from tagcast.renderer.context import headless_context
    from tagcast.renderer.renderer import check_frame_size, render_image

    focus, size = check_render(volume, focus=focus, object_modes=object_modes, size=size,
                               spacing=spacing, azimuth=azimuth, elevation=elevation, zoom=zoom,
                               mode=mode, background=background, step=step, labels=labels,
                               lut=lut)
    refuse_another_grid(volume, labels)       # two loaded files: voxel i must be voxel i
    vol = scene.as_volume(volume, spacing=spacing)
    lab = scene.as_labels(labels, vol)
    table = scene.scene_lut(lab, lut)
    scene.apply_focus(table, lab, focus, object_modes)
    settings = scene.scene_settings(vol, lab, mode=mode, shading=shading, step=step, skip=skip,
                                    context=context, background=background, tf=tf,
                                    normals_from=scene.normals_for_one_picture(vol.data.shape, size))
    cam = scene.scene_camera(vol, view=view, azimuth=azimuth, elevation=elevation, zoom=zoom)
    ctx = headless_context()
    w, h = (int(v) for v in size)
    check_frame_size(ctx, w, h)
    # a volume too big for the GPU budget: the finest pyramid level that fits, as tagcast render
    from tagcast.renderer.context import gl_limits
    from tagcast.scene_open import fit_scene, gpu_budget

    normals = scene.budgets_normals_texture(settings, lab is not None)
    vol, lab, _ = fit_scene(vol, lab, gpu_budget(ctx, None), normals=normals,
                            max_3d=gl_limits(ctx)["max_3d"])
    return render_image(vol, lab, table, cam, settings, (w, h), ctx=ctx)


def view(volume=None, labels=None, lut=None, *, spacing=None, size=(1280, 800)) -> int:
    """Open the interactive viewer on a volume (array or Volume; the demo when None) and
    block until the window closes.  Needs a display."""
    check_view(volume, labels, lut, spacing=spacing, size=size)
    from tagcast.model.state import ViewerState
    from tagcast.viewer.actions import scene as scene_actions
    from tagcast.viewer.window import ViewerWindow

    state = ViewerState()
    if volume is None:
        from tagcast.assets.demo import load_demo

        vol, lab, table = load_demo()
        table = scene.scene_lut(lab, lut) if lut is not None else table
    else:
        refuse_another_grid(volume, labels)
        vol = scene.as_volume(volume, spacing=spacing)
        lab = scene.as_labels(labels, vol)
        table = scene.scene_lut(lab, lut) if lab is not None else None
    scene_actions.load_scene(state, vol, lab, table)
    return ViewerWindow(state, size).run()
