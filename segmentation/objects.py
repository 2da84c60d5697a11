"""Phase 2.1: the object table the renderer and the panel use (one row per non-zero ID)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from . import _kernels
from .errors import SegmentationError


@dataclass
class ObjectInfo:
    """One segmented object.

    Attributes
    ----------
    id : int — the label value in ``SegmentResult.labels`` (1..N; 0 is anonymous).
    voxel_count : int
    volume_ml : float — voxel_count × voxel volume (mm³) / 1000.  For a 2D image a pixel
      counts as 1 mm deep, so ``volume_ml * 1000`` is the area in mm².
    bbox : tuple of (lo, hi) index tuples — inclusive lower, exclusive upper corner per axis.
    centroid : tuple of float — mean voxel index per axis.
    mean_intensity : float — mean of the input image (grey, in input units) over the object.
    cluster : int — the intensity cluster it came from (differs from ``id`` after the epsilon
      split; 0-based, in brightness order).
    """

    id: int
    voxel_count: int
    volume_ml: float
    bbox: tuple
    centroid: tuple
    mean_intensity: float
    cluster: int

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        d = asdict(self)
        d["bbox"] = [list(d["bbox"][0]), list(d["bbox"][1])]
        d["centroid"] = list(d["centroid"])
        return d


def object_table(labels, image, *, spacing=None, cluster_of=None) -> list[ObjectInfo]:
    """Per-ID statistics of a label array (ID 0 is left out; absent IDs are left out).

    Parameters
    ----------
    labels : integer ndarray, 2D or 3D
    image : ndarray of the same shape (grey intensities)
    spacing : sequence of float (mm per axis) or None (1 mm)
    cluster_of : sequence or None — ``cluster_of[id]`` for the ``cluster`` field (default id).

    Examples
    --------
    >>> lab = np.array([[0, 1, 1], [0, 0, 2]], np.uint8)
    >>> img = np.array([[0., 10., 20.], [0., 0., 5.]])
    >>> [(o.id, o.voxel_count, o.mean_intensity, o.bbox) for o in object_table(lab, img)]
    [(1, 2, 15.0, ((0, 1), (1, 3))), (2, 1, 5.0, ((1, 2), (2, 3)))]
    """
    lab = np.asarray(labels)
    img = np.asarray(image)
    if lab.shape != img.shape or lab.ndim not in (2, 3):
        raise SegmentationError(f"object_table: labels {lab.shape} and image {img.shape} must be "
                                "2D or 3D arrays of the same shape")
    nd = lab.ndim
    spacing = (1.0,) * nd if spacing is None else tuple(float(s) for s in spacing)
    if len(spacing) != nd:
        raise SegmentationError(f"object_table: spacing {spacing} does not match labels shape "
                                f"{lab.shape}")
    shape3 = (1,) * (3 - nd) + lab.shape
    nlab = int(lab.max(initial=0)) + 1
    cnt, csum, isum, lo, hi = _kernels.object_stats(
        np.ascontiguousarray(lab).reshape(shape3),
        np.ascontiguousarray(img, np.float32).reshape(shape3), nlab)
    voxel_ml = float(np.prod(spacing)) / 1000.0
    axes = slice(3 - nd, 3)
    out = []
    for i in range(1, nlab):
        n = int(cnt[i])
        if n == 0:
            continue
        out.append(ObjectInfo(
            id=i, voxel_count=n, volume_ml=n * voxel_ml,
            bbox=(tuple(int(v) for v in lo[i, axes]), tuple(int(v) + 1 for v in hi[i, axes])),
            centroid=tuple(float(v) / n for v in csum[i, axes]),
            mean_intensity=float(isum[i]) / n,
            cluster=int(cluster_of[i]) if cluster_of is not None else i))
    return out
