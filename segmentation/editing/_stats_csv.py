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


def stats_csv(rows, names=None) -> str:
    """CSV text of :func:`object_stats` rows; ``names`` ({value: name}) adds a ``name`` column.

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
    head = list(COLUMNS)
    if names is not None:
        head.insert(1, "name")
    out.writerow(head)
    for r in rows:
        cells = [_cell(x) for x in r.row()]
        if names is not None:
            cells.insert(1, names.get(r.value, ""))
        out.writerow(cells)
    return buf.getvalue()
