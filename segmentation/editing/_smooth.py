"""Smoothing of label objects: median, opening, closing, Gaussian, and joint (Slicer's Smoothing
effect).  Kernels are in mm, so anisotropic voxels get an ellipsoid of the right size."""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage as ndi

from . import _validate as v

METHODS = ("median", "opening", "closing", "gaussian", "joint")


def _footprint(mm: float, spacing) -> np.ndarray:
    """An ellipsoid ``mm`` across (at least the centre voxel)."""
    return v.ball(mm / 2.0, spacing)


def _sigma(mm: float, spacing) -> list[float]:
    return [mm / s for s in spacing]


def _one(mask: np.ndarray, method: str, mm: float, spacing) -> np.ndarray:
    """The smoothed mask (``mask`` is already cropped with room for the kernel)."""
    if method == "median":
        return ndi.median_filter(mask.view(np.uint8), footprint=_footprint(mm, spacing),
                                 mode="mirror") > 0
    if method == "opening":
        return ndi.binary_opening(mask, structure=_footprint(mm, spacing), border_value=1) & mask
    if method == "closing":   # padded: a closing must not erode from the array's edge
        fp = _footprint(mm, spacing)
        pad = [(n // 2 + 1,) * 2 for n in fp.shape]
        closed = ndi.binary_closing(np.pad(mask, pad), structure=fp)
        return closed[tuple(slice(p, p + n) for (p, _), n in zip(pad, mask.shape))] | mask
    return ndi.gaussian_filter(mask.astype(np.float32), _sigma(mm, spacing), mode="mirror") > 0.5


def _room(method: str, mm: float, spacing) -> list[int]:
    """Voxels to pad the object's box so the kernel sees all it needs."""
    reach = 3.0 * mm if method in ("gaussian", "joint") else mm
    return [int(math.ceil(reach / s)) + 2 for s in spacing]


def _joint(lab: np.ndarray, mm: float, spacing) -> np.ndarray:
    """Every voxel takes the label (background included) whose Gaussian-smoothed indicator is
    largest there: all objects at once, so no gaps and no overlaps appear between them."""
    sigma = _sigma(mm, spacing)
    best = ndi.gaussian_filter((lab == 0).astype(np.float32), sigma, mode="mirror")
    out = np.zeros_like(lab)
    for val in v.object_values(lab):
        obj = lab == val
        box = v.bbox(obj, _room("joint", mm, spacing))
        score = ndi.gaussian_filter(obj[box].astype(np.float32), sigma, mode="mirror")
        win = score > best[box]
        best[box][win] = score[win]
        out[box][win] = val
    return out


def _refuse_a_kernel_wider_than_the_labels(method: str, mm: float, shape, spacing) -> None:
    """A kernel (or σ) beyond the labels' diagonal covers all of them from every voxel: it is
    a typo (``mm=3e3``), and its footprint alone would not fit in memory (1e9 mm asked for
    7 GB before the first voxel)."""
    diagonal = math.sqrt(sum((n * s) ** 2 for n, s in zip(shape, spacing)))
    if mm > diagonal:
        what = "σ" if method in ("gaussian", "joint") else "kernel"
        raise v.EditingError(f"{method} smoothing: a {mm:g} mm {what} is wider than the labels "
                             f"({diagonal:.4g} mm across their diagonal); use at most "
                             f"{diagonal:.4g} mm")


def smooth(labels, value=None, *, method="median", mm=3.0, spacing=None):
    """Smooth one object (``value``) or every object of ``labels``.

    Parameters
    ----------
    labels : ndarray of int, 2D or 3D
    value : int, optional
        The object to smooth; None smooths each object in turn (``joint``: all together).
    method : {"median", "opening", "closing", "gaussian", "joint"}
        ``median``: majority in an ellipsoid ``mm`` across (removes spikes, fills notches);
        ``opening``: removes parts thinner than the kernel; ``closing``: fills gaps and holes
        narrower than the kernel; ``gaussian``: the indicator smoothed with σ = ``mm``,
        thresholded at 0.5; ``joint``: each voxel takes the label whose smoothed indicator
        is largest (σ = ``mm``) — all objects at once, without gaps or overlaps between them.
    mm : float
        Kernel diameter in mm (median, opening, closing) or the Gaussian's σ in mm.
    spacing : sequence of float, optional
        Voxel size in mm per axis (default 1 mm).

    Returns
    -------
    ndarray
        New labels.  Except with ``joint``, smoothing removes voxels of the object it smooths
        (they become 0) and adds only background voxels: other objects are never changed.

    Examples
    --------
    >>> import numpy as np
    >>> lab = np.zeros((12, 12), np.uint8); lab[3:9, 3:9] = 1; lab[2, 5] = 1   # a spike
    >>> out = smooth(lab, 1, method="opening", mm=3.0)
    >>> int(out[2, 5]), int(out[5, 5])
    (0, 1)
    """
    lab = v.check_labels(labels)
    meth = v.check_choice(method, METHODS, "method")
    d = v.check_mm(mm)
    sp = v.check_spacing(spacing, lab.ndim)
    _refuse_a_kernel_wider_than_the_labels(meth, d, lab.shape, sp)
    if meth == "joint":
        if value is not None:
            raise v.EditingError("joint smoothing smooths all objects together; leave value=None")
        return _joint(lab, d, sp)
    values = v.object_values(lab) if value is None else [v.check_value(lab, value)]
    out = lab.copy()
    for val in values:
        obj = lab == val
        box = v.bbox(obj, _room(meth, d, sp))
        sm = _one(obj[box], meth, d, sp)
        here = out[box]
        here[obj[box] & ~sm & (here == val)] = 0
        here[sm & (lab[box] == 0) & (here == 0)] = val
    return out
