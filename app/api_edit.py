"""The Python API's label-editing tools (re-exported as ``tagcast.<name>`` and from
:mod:`tagcast.api`): Grow from seeds and the Segment Editor's core tools on arrays or loaded
volumes.

Labels go in and come out as label *values* (the numbers in the label file): a
:class:`~tagcast.model.labels.LabelVolume` is read in its file values and its spacing; a bare
array is on 1 mm voxels unless ``spacing=`` says otherwise.  Every function returns a new numpy
array and never changes its input; other objects keep their voxels unless ``overwrite=True``.
The operations themselves are :mod:`tagcast.segmentation.editing` (pure functions on arrays);
this layer only unpacks volumes and turns their errors into :class:`~tagcast.errors.TagcastError`.

>>> import numpy as np, tagcast
>>> seg = np.zeros((20, 20, 20), np.uint8); seg[8:12, 8:12, 8:12] = 3
>>> int((tagcast.margin(seg, 3, 2.0) == 3).sum()), int((tagcast.margin(seg, 3, -1.0) == 3).sum())
(312, 8)
"""

from __future__ import annotations

from contextlib import contextmanager

import numpy as np

from tagcast.errors import TagcastError


@contextmanager
def _clean_errors():
    """The backend's one-line errors as TagcastError."""
    from tagcast.segmentation import SegmentationError

    try:
        yield
    except SegmentationError as err:
        raise TagcastError(str(err)) from None


def _spacing_of(obj, spacing, what: str):
    """The spacing a Volume/LabelVolume carries, or ``spacing`` for a bare array."""
    carried = getattr(obj, "spacing", None)
    if carried is not None and not isinstance(obj, np.ndarray):
        if spacing is not None:
            raise TagcastError(f"spacing= is for numpy arrays; the {what} carries its own spacing")
        return tuple(float(s) for s in carried)
    return spacing


def _label_array(labels, what: str = "labels") -> np.ndarray:
    """File label values from a LabelVolume, or an integer array as it is."""
    from tagcast.model.labels import LabelVolume

    if isinstance(labels, LabelVolume):
        return labels.original()
    if labels is None or isinstance(labels, (str, bytes)) or np.ndim(labels) == 0:
        raise TagcastError(f"{what}: expected a LabelVolume or an integer array, got {labels!r:.60}")
    return np.asarray(labels)


def _image_array(image, what: str = "image") -> np.ndarray:
    from tagcast.model.volume import Volume

    if isinstance(image, Volume):
        return np.asarray(image.data)
    if image is None or isinstance(image, (str, bytes)) or np.ndim(image) == 0:
        raise TagcastError(f"{what}: expected a Volume or a numeric array, got {image!r:.60}")
    return np.asarray(image)


def _spacing_of_image(image):
    """The spacing a Volume image carries (None for an array or no image): labels given as a
    bare array beside it lie on its grid, so their mL and mm² are in its voxels."""
    from tagcast.model.volume import Volume

    return tuple(float(s) for s in image.spacing) if isinstance(image, Volume) else None


def refuse_another_grid(image, labels, what: str = "labels") -> None:
    """A loaded scan and a segmentation loaded without ``like=`` meet as two arrays: when their
    grids differ (voxel size, origin, orientation), voxel i of one is not voxel i of the other
    and every number would be silently wrong."""
    from tagcast.io.load import _check_same_grid
    from tagcast.model.labels import LabelVolume
    from tagcast.model.volume import Volume

    if not (isinstance(image, Volume) and isinstance(labels, LabelVolume)):
        return
    try:
        _check_same_grid(labels.path or what, labels.ids.shape, labels.affine, image)
    except TagcastError as err:
        raise TagcastError(f"{err} (tagcast.load_labels(path, like=volume) says so when loading)") \
            from None


def _grow_spacing(spacing, ndim: int):
    """``spacing`` as floats (the backend checks the count and sign), or a one-line error."""
    if spacing is None:
        return None
    try:
        return tuple(float(x) for x in np.asarray(spacing, dtype=object).ravel())
    except (TypeError, ValueError):
        raise TagcastError(f"spacing must be {ndim} positive numbers (mm per array axis), got "
                           f"{spacing!r:.60}") from None


def _check_background(background):
    """A seed value (an integer) or None: 9.5 and "9" were taken as 9 without a word."""
    if background is None:
        return None
    if isinstance(background, (bool, np.bool_)) or not isinstance(background, (int, np.integer)):
        raise TagcastError(f"background must be a seed value (an integer) or None, got "
                           f"{background!r:.60}")
    return int(background)


def _check_seed_values(seeds: np.ndarray) -> None:
    """Seeds the grow can take: values within int64 (a uint64 value of 2**64 - 1 came back as
    nothing, its object gone) and at least one unpainted voxel (else nothing is left to grow
    and the "result" would be the seeds)."""
    if seeds.dtype == np.uint64 and seeds.size and int(seeds.max()) >= 2 ** 63:
        raise TagcastError(f"seed value {int(seeds.max())} is out of range: label values are "
                           "64-bit signed integers (below 2**63); renumber the seeds")
    if seeds.dtype.kind in "biu" and seeds.ndim in (2, 3) and seeds.size and bool(np.all(seeds != 0)):
        raise TagcastError("every voxel is a seed: nothing is left to grow (the result would be "
                           "the seeds); leave the voxels to grow unpainted (0)")


def _labels_and_spacing(labels, spacing):
    return _label_array(labels), _spacing_of(labels, spacing, "LabelVolume")


def grow(image, seeds, *, background=None, method=None, spacing=None) -> np.ndarray:
    """Grow from seeds: every seed value of ``seeds`` grows into the object with that value on
    ``image`` (:func:`tagcast.segmentation.grow_from_seeds`; ``method`` one of
    ``tagcast.segmentation.GROW_METHODS``, None for the default).  ``background`` is the seed
    value that marks background (it becomes 0).  ``seeds`` loaded from a segmentation the viewer
    saved (``.seg.nrrd`` with a seed layer) grows that seed layer, background seeds included,
    as ``tagcast grow --seeds`` does; the voxels it marks as cut from an object since its
    Accept are never that object's again (another object or the background may take them; with
    a method that cannot bar one object alone, ``auto``/``vote``/``adaptive-selftrain``/
    ``adaptive-agree``, they stay out of the grow, 0), and those it marks as added to an object
    since stay that object, as the viewer keeps both when it re-grows that object.
    Returns labels in seed values."""
    from tagcast import segmentation

    img = _image_array(image)
    sp = _grow_spacing(_spacing_of(image, spacing, "Volume"), img.ndim)
    kw = {} if method is None else {"method": method}
    if method is not None and method not in segmentation.GROW_METHODS:
        raise TagcastError(f"method {method!r}: use one of {', '.join(segmentation.GROW_METHODS)}")
    refuse_another_grid(image, seeds, "seeds")
    seed_values, background = _seeds_to_grow(seeds, _check_background(background))
    back = None
    if _is_seed_layer(seeds):      # its markers (cut from / added to V): no seeds
        from tagcast.io.seed_codes import grow_barrier, grow_records, put_back
        from tagcast.segmentation.grow import BARRIER_METHODS, DEFAULT_METHOD

        barred = (method or DEFAULT_METHOD) in BARRIER_METHODS   # else cut voxels kept out
        layer = seed_values
        seed_values, mask, back = grow_records(layer, cuts_barred=barred)
        if mask is not None:
            kw["mask"] = mask
        barrier = grow_barrier(layer) if barred else None
        if barrier is not None:
            kw["barrier"] = barrier
    _check_seed_values(np.asarray(seed_values))
    with _clean_errors():
        out = segmentation.grow_from_seeds(img, seed_values, background=background,
                                           spacing=sp, **kw)
    return out if back is None else put_back(out, back)


def _is_seed_layer(seeds) -> bool:
    """Whether ``seeds`` is a segmentation the viewer saved with its seed layer."""
    from tagcast.model.labels import LabelVolume

    return isinstance(seeds, LabelVolume) and seeds.metadata.get("seeds") is not None


#: the value of background seeds in a viewer segmentation's seed layer (as ``tagcast grow``)
VIEWER_BACKGROUND_SEED = -1


def _seeds_to_grow(seeds, background):
    """(seed values, background value): a segmentation the viewer saved (a ``.seg.nrrd`` with
    its seed layer) gives that layer, its background seeds as ``background`` unless one is
    given — its objects are the last result, not seeds — as ``tagcast grow --seeds`` reads it;
    anything else is taken as it is."""
    from tagcast.model.labels import LabelVolume

    layer = seeds.metadata.get("seeds") if isinstance(seeds, LabelVolume) else None
    if layer is None:
        return _label_array(seeds, "seeds"), background
    layer = np.asarray(layer)
    if background is None and (layer == VIEWER_BACKGROUND_SEED).any():
        background = VIEWER_BACKGROUND_SEED
    return layer, background


def fill_between_slices(labels, values=None, axis=None, *, overwrite=False) -> np.ndarray:
    """Objects drawn on a few slices filled in on the slices between (morphological contour
    interpolation); ``values`` the objects (default all), ``axis`` the slice axis (default:
    found per object)."""
    from tagcast.segmentation.editing import fill_between_slices as _fill

    with _clean_errors():
        return _fill(_label_array(labels), values, axis=axis, overwrite=overwrite)


def smooth(labels, value=None, method: str = "median", mm: float = 3.0, spacing=None) -> np.ndarray:
    """Smooth object ``value`` (or every object): ``median``, ``opening``, ``closing`` (kernel
    ``mm`` across), ``gaussian`` or ``joint`` (σ = ``mm``; joint smooths all objects together,
    without gaps or overlaps)."""
    from tagcast.segmentation.editing import smooth as _smooth

    lab, sp = _labels_and_spacing(labels, spacing)
    _refuse_a_kernel_of_one_voxel(method, mm, sp)
    with _clean_errors():
        return _smooth(lab, value, method=method, mm=mm, spacing=sp)


def _finest(spacing) -> float:
    """The smallest voxel size in mm (1 mm voxels when no spacing is given; a malformed spacing
    counts as 1 mm here and is refused by the backend, with its reason)."""
    try:
        return min(float(s) for s in spacing) if spacing is not None else 1.0
    except (TypeError, ValueError):
        return 1.0


def _number(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return None   # not a number: the backend refuses it, with its reason


def _refuse_a_kernel_of_one_voxel(method, mm, spacing) -> None:
    """A median / opening / closing kernel under two voxels across holds only the centre voxel
    and would return the labels unchanged: refused (as the Edit tab refuses it)."""
    d = _number(mm)
    if method not in ("median", "opening", "closing") or d is None or d <= 0:
        return
    least = 2.0 * _finest(spacing)
    if d + 1e-9 < least:
        raise TagcastError(f"{method} smoothing: a {d:g} mm kernel is 1 voxel here (under two "
                           f"voxels across): it changes nothing; use {least:g} mm or more")


def margin(labels, value, mm, *, spacing=None, overwrite=False) -> np.ndarray:
    """Grow object ``value`` by ``mm`` (negative shrinks), Euclidean in mm; grows only into
    background unless ``overwrite``."""
    from tagcast.segmentation.editing import margin as _margin

    lab, sp = _labels_and_spacing(labels, spacing)
    d, finest = _number(mm), _finest(sp)
    if d is not None and abs(d) + 1e-6 < finest:   # no voxel centre lies that close
        raise TagcastError(f"margin {d:g} mm is under one voxel here ({finest:g} mm), so no voxel "
                           f"would change; use {finest:g} mm or more (negative to shrink)")
    with _clean_errors():
        return _margin(lab, value, mm, spacing=sp, overwrite=overwrite)


def hollow(labels, value, mm, *, spacing=None) -> np.ndarray:
    """Object ``value`` reduced to a shell ``mm`` thick inside its surface."""
    from tagcast.segmentation.editing import hollow as _hollow

    lab, sp = _labels_and_spacing(labels, spacing)
    with _clean_errors():
        return _hollow(lab, value, mm, spacing=sp)


def logical(op, labels, a, b=None, *, overwrite=False) -> np.ndarray:
    """``copy``, ``add``, ``subtract``, ``intersect`` or ``invert`` object ``a`` with ``b``
    (a label value or a boolean mask on the labels' grid)."""
    from tagcast.segmentation.editing import logical as _logical

    with _clean_errors():
        return _logical(op, _label_array(labels), a, b, overwrite=overwrite)


def threshold(image, low=None, high=None, *, labels=None, value=None, overwrite=False) -> np.ndarray:
    """The voxels with ``low <= intensity <= high``: a boolean mask, or with ``labels`` and
    ``value`` new labels where that range (over background) became ``value``."""
    from tagcast.segmentation.editing import threshold as _threshold

    refuse_another_grid(image, labels)
    lab = None if labels is None else _label_array(labels)
    with _clean_errors():
        return _threshold(_image_array(image), low, high, labels=lab, value=value, overwrite=overwrite)


def scissors(labels, outline, *, value=None, operation: str = "erase_inside", axis=None, index=None,
             projection=None, overwrite=False) -> np.ndarray:
    """Erase or fill inside/outside a closed outline drawn in a slice view (``axis``, and
    ``index`` for one slice) or in a 3D view (``projection``: voxel → screen matrix)."""
    from tagcast.segmentation.editing import scissors as _scissors

    with _clean_errors():
        return _scissors(_label_array(labels), outline, value=value, operation=operation, axis=axis,
                         index=index, projection=projection, overwrite=overwrite)


def object_stats(labels, image=None, *, spacing=None, surface: bool = True) -> list:
    """One row per object: value, voxels, volume_ml, mean/sd/min/max of ``image`` (NaN
    without one), surface_mm2 (marching cubes).  Bare-array labels take the spacing of a
    ``Volume`` image (else ``spacing=``, else 1 mm voxels).  A ``LabelVolume``'s objects
    without voxels (a ``.seg.nrrd``'s empty segments) are rows of 0 voxels with NaN
    intensities, as in ``tagcast stats`` and the viewer's table.  Rows are
    :class:`~tagcast.segmentation.editing.ObjectStats`;
    :func:`tagcast.segmentation.editing.stats_csv` turns them into CSV."""
    from tagcast.model.label_stats import label_stats
    from tagcast.model.labels import LabelVolume
    from tagcast.segmentation.editing import object_stats as _stats

    if not isinstance(surface, (bool, np.bool_)):   # surface="no" is truthy: it was computed
        raise TagcastError(f"surface must be True or False, got {surface!r:.60}")
    refuse_another_grid(image, labels)
    if isinstance(labels, LabelVolume):
        _spacing_of(labels, spacing, "LabelVolume")            # refuses spacing= beside its own
        img = None if image is None else _image_array(image)
        with _clean_errors():
            return label_stats(labels, img, surface=surface)
    lab, sp = _labels_and_spacing(labels, spacing)
    carried = _spacing_of_image(image)
    given = None if sp is None or carried is None else _grow_spacing(sp, lab.ndim)
    if given is not None and (len(given) != len(carried) or not np.allclose(given, carried)):
        # the labels lie on the image's grid: another spacing= gave mL and mm² of other voxels
        raise TagcastError(f"spacing={spacing!r:.40} differs from the Volume image's own spacing "
                           f"{carried}: the labels lie on its grid; leave spacing= out")
    if sp is None and isinstance(labels, np.ndarray):
        sp = carried
    img = None if image is None else _image_array(image)
    with _clean_errors():
        return _stats(lab, img, spacing=sp, surface=surface)


EDIT_API = ["grow", "fill_between_slices", "threshold", "scissors", "smooth", "margin", "hollow",
            "logical", "object_stats"]
