"""The statistics table as CSV text (one header row, then one row per object)."""

from __future__ import annotations

import csv
import io
import math

from ._stats import COLUMNS


def _cell(x) -> str:
    if isinstance(x, float):
        return "" if math.isnan(x) else f"{x:.6g}"
    return str(x)


def columns(ndim: int = 3) -> list[str]:
    """The column names for labels of ``ndim`` dimensions: 2D labels have an area (mm²) and a
    perimeter (mm) where 3D ones have a volume (mL) and a surface (mm²)."""
    if ndim == 2:
        return ["value", "pixels", "area_mm2", "mean", "sd", "min", "max", "perimeter_mm"]
    return list(COLUMNS)


def cells(row, ndim: int = 3) -> list:
    """One row's values in the order of :func:`columns` (2D: the area in mm², not mL)."""
    out = list(row.row())
    if ndim == 2:
        out[2] = row.volume_ml * 1000.0
    return out


def stats_csv(rows, names=None, ndim: int = 3) -> str:
    """CSV text of :func:`object_stats` rows; ``names`` ({value: name}) adds a ``name`` column;
    ``ndim`` 2 names the columns for 2D labels (pixels, area_mm2, perimeter_mm).

    Examples
    --------
    >>> import numpy as np
    >>> from tagcast.segmentation.editing import object_stats
    >>> lab = np.zeros((4, 4, 4), np.uint8); lab[1:3, 1:3, 1:3] = 2
    >>> print(stats_csv(object_stats(lab, surface=False), {2: "liver"}), end="")
    value,name,voxels,volume_ml,mean,sd,min,max,surface_mm2
    2,liver,8,0.008,,,,,
    """
    buf = io.StringIO()
    out = csv.writer(buf, lineterminator="\n")
    head = columns(ndim)
    if names is not None:
        head.insert(1, "name")
    out.writerow(head)
    for r in rows:
        line = [_cell(x) for x in cells(r, ndim)]
        if names is not None:
            line.insert(1, names.get(r.value, ""))
        out.writerow(line)
    return buf.getvalue()
