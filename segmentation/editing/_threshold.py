"""Threshold: the voxels whose intensity lies in a range, as a mask or painted as an object."""

from __future__ import annotations

import math

import numpy as np

from . import _validate as v


def _bound(x, name):
    if x is None:
        return None
    try:
        f = float(x)
    except (TypeError, ValueError):
        raise v.EditingError(f"{name} must be a number (an intensity), got {x!r}") from None
    if math.isnan(f):
        raise v.EditingError(f"{name} is NaN; give an intensity")
    return f


def threshold(image, low=None, high=None, *, labels=None, value=None, overwrite=False):
    """The voxels of ``image`` with ``low <= intensity <= high`` (either bound may be None).

    Without ``labels`` the result is that boolean mask (e.g. an editable area for painting);
    with ``labels`` and ``value`` it is new labels where the in-range voxels that are background
    (or any voxel, with ``overwrite``) become ``value``.

    Parameters
    ----------
    image : ndarray, 2D or 3D numeric
    low, high : float, optional
        Inclusive intensity range; None leaves that side open.
    labels : ndarray of int, optional
        Labels on the image's grid to paint into.
    value : int, optional
        The object the range becomes (needs ``labels``; may be a new value).
    overwrite : bool
        Paint over other objects too.

    Returns
    -------
    ndarray of bool (no labels) or of the labels' dtype

    Examples
    --------
    >>> import numpy as np
    >>> ct = np.array([[-1000, 40, 60, 400]])
    >>> threshold(ct, 30, 100)
    array([[False,  True,  True, False]])
    >>> threshold(ct, 30, 100, labels=np.array([[0, 0, 7, 0]], np.uint8), value=5)
    array([[0, 5, 7, 0]], dtype=uint8)
    """
    img = np.asarray(image)
    if img.ndim not in (2, 3) or img.size == 0:
        raise v.EditingError(f"image must be a 2D or 3D array, got shape {img.shape}")
    img = v.check_image(img, img.shape)
    lo, hi = _bound(low, "low"), _bound(high, "high")
    if lo is not None and hi is not None and lo > hi:
        raise v.EditingError(f"low {lo:g} is above high {hi:g}; give low <= high")
    inside = np.ones(img.shape, bool)
    if lo is not None:
        inside &= img >= lo
    if hi is not None:
        inside &= img <= hi
    if labels is None:
        if value is not None:
            raise v.EditingError("value= needs labels= to paint into")
        return inside
    lab = v.check_labels(labels)
    if lab.shape != img.shape:
        raise v.EditingError(f"labels shape {lab.shape} differs from the image shape {img.shape}; "
                             "they must be on the same grid")
    if value is None:
        raise v.EditingError("labels= needs value=: the object the range becomes")
    val = v.check_value(lab, value, present=False)
    out = v.widened(lab, val)
    out[inside & ((lab != val) if overwrite else (lab == 0))] = val
    return out
