"""Logical operators between objects (Slicer's Logical operators effect), on one label map."""

from __future__ import annotations

import numpy as np

from . import _validate as v

OPERATIONS = ("copy", "add", "subtract", "intersect", "invert")


def _modifier(lab: np.ndarray, b, op: str) -> tuple[np.ndarray, int | None]:
    """The modifier set: a label value of ``lab`` or a boolean mask on its grid."""
    if b is None:
        raise v.EditingError(f"logical {op!r} needs a modifier b: a label value or a boolean mask")
    if isinstance(b, np.ndarray) and b.dtype == bool:
        return v.check_mask(b, lab.shape, "b"), None
    if isinstance(b, np.ndarray):
        raise v.EditingError(f"b must be a label value or a boolean mask, got an array of dtype "
                             f"{b.dtype}")
    bv = v.check_value(lab, b, "b")
    return lab == bv, bv


def logical(op, labels, a, b=None, *, overwrite=False):
    """Combine object ``a`` with a modifier ``b`` (a label value or a boolean mask).

    ``copy``: a becomes exactly b; ``add``: a ∪ b; ``subtract``: a \\ b; ``intersect``: a ∩ b;
    ``invert``: a becomes everything that was not a (``b`` unused).  One label map holds one
    value per voxel, so where a grows into the voxels of object ``b`` those move to a; other
    objects keep their voxels unless ``overwrite``.  Voxels a loses become 0.

    Parameters
    ----------
    op : {"copy", "add", "subtract", "intersect", "invert"}
    labels : ndarray of int, 2D or 3D
    a : int
        The object changed (for ``copy``, ``add`` and ``invert`` it may be a new value).
    b : int or ndarray of bool, optional
    overwrite : bool
        Let a take voxels of objects other than b.

    Returns
    -------
    ndarray
        New labels (dtype widened when a does not fit it).

    Examples
    --------
    >>> import numpy as np
    >>> lab = np.array([[1, 1, 0, 2, 2]], np.uint8)
    >>> box = np.array([[False, True, True, True, False]])
    >>> logical("add", lab, 1, box)
    array([[1, 1, 1, 2, 2]], dtype=uint8)
    >>> logical("add", lab, 1, box, overwrite=True)
    array([[1, 1, 1, 1, 2]], dtype=uint8)
    >>> logical("intersect", lab, 1, box)
    array([[0, 1, 0, 2, 2]], dtype=uint8)
    """
    lab = v.check_labels(labels)
    oper = v.check_choice(op, OPERATIONS, "op")
    av = v.check_value(lab, a, "a", present=oper in ("subtract", "intersect"))
    obj = lab == av
    if oper == "invert":
        if b is not None:   # it was ignored: a user who gave one meant another operation
            raise v.EditingError("invert takes no modifier b (a becomes everything that was not "
                                 "a); leave b=None, or choose copy, add, subtract or intersect")
        target, bv = ~obj, None
    else:
        mod, bv = _modifier(lab, b, oper)
        if bv == av:
            raise v.EditingError(f"a and b are both {av}: give two different objects")
        target = {"copy": mod, "add": obj | mod, "subtract": obj & ~mod,
                  "intersect": obj & mod}[oper]
    out = v.widened(lab, av)
    out[obj & ~target] = 0
    takes = target & ~obj
    if not overwrite:
        takes &= (lab == 0) | ((lab == bv) if bv is not None else False)
    out[takes] = av
    return out
