"""Hollow: replace one object by a shell of a given thickness inside its surface."""

from __future__ import annotations

from . import _validate as v
from ._margin import _EPS, inner_distance


def hollow(labels, value, mm, *, spacing=None):
    """Keep only a shell ``mm`` thick inside the surface of object ``value``.

    A voxel of the object stays when the Euclidean distance (mm) from its centre to the nearest
    voxel outside the object is at most ``mm``: the object minus its erosion by a ball of radius
    ``mm`` (the array's edge is not a surface).  The inside becomes 0.  A shell thinner than
    the smallest voxel spacing holds no voxel centre — it would remove the whole object — and
    is refused.

    Parameters
    ----------
    labels : ndarray of int, 2D or 3D
    value : int
        The object to hollow; it must occur in ``labels``.
    mm : float
        Shell thickness in mm (> 0).
    spacing : sequence of float, optional
        Voxel size in mm per axis (default 1 mm).

    Returns
    -------
    ndarray
        New labels (same dtype); other objects are untouched.

    Examples
    --------
    >>> import numpy as np
    >>> lab = np.zeros((1, 7, 7), np.uint8); lab[0, 1:6, 1:6] = 4
    >>> shell = hollow(lab, 4, 1.0)
    >>> int((shell == 4).sum()), int(shell[0, 3, 3])
    (16, 0)
    """
    lab = v.check_labels(labels)
    val = v.check_value(lab, value)
    d = v.check_mm(mm)
    sp = v.check_spacing(spacing, lab.ndim)
    if d + _EPS < min(sp):
        raise v.EditingError(f"a {d:g} mm shell is thinner than the voxels ({min(sp):g} mm): "
                             f"it would remove the whole object; use {min(sp):g} mm or more")
    obj = lab == val
    box = v.bbox(obj, 1)
    dist = inner_distance(obj, box, sp)
    out = lab.copy()
    out[box][obj[box] & (dist > d + _EPS)] = 0
    return out
