"""Where the ``"adaptive"`` front's paths start on the relief: the ridge a seed stands on.

The adaptive cost is the highest relief crossed on a path plus a small path sum
(:func:`.grow_kernels.grow_front_mixed`).  By default a seed starts at ridge 0: its own relief
is not counted.  A stroke painted *on* an edge — a correction dab at an object's boundary, half
on the object's slope — then floods the neighbouring basin paying only the relief beyond the
dab, below the ridges that basin's own object crossed inside it, and takes the object's far
voxels (docs/grow.md, "One background dab that shrinks the liver, measured").  The marker
watershed does not: a marker enters the flood at its own level.

``SeedGrower(seed_relief=...)`` picks the rule:

``"voxel"``
    every seed voxel starts at its own relief;
``"stroke"``
    every voxel of a stroke — the 26-connected seed voxels of one value — starts at the
    stroke's lowest relief: a stroke that reaches flat ground inside its object starts from
    there (as without the rule), one that lies wholly on an edge crosses it only by paying it.

>>> import numpy as np
>>> relief = np.array([0.0, 5.0, 6.0, 0.2, 4.0], np.float32)
>>> seeds = np.array([[[0, 1, 1, 0, 2]]]).ravel()
>>> index = np.flatnonzero(seeds)
>>> start_ridge(relief, index, seeds[index], (1, 1, 5), "stroke").tolist()
[5.0, 5.0, 4.0]
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi

MODES = ("voxel", "stroke")


def start_ridge(relief, index, values, grid, mode):
    """float32 start ridge of the seed voxels ``index`` (flat, sorted) carrying ``values``."""
    r = np.asarray(relief[index], np.float32)
    if mode == "voxel" or index.size == 0:
        return r.copy()
    stroke = stroke_ids(index, values, grid)
    low = np.full(int(stroke.max()) + 1, np.inf, np.float32)
    np.minimum.at(low, stroke, r)
    return low[stroke]


def stroke_ids(index, values, grid):
    """Stroke number (0..S-1) of each seed voxel: its 26-connected component among the seed
    voxels of its own value.  One labelling of all seeds; a component holding several values
    (strokes of two values touching) is split by value and relabelled in its box."""
    mask = np.zeros(int(np.prod(grid)), bool)
    mask[index] = True
    full = np.ones((3,) * len(grid), bool)
    comp, n = ndi.label(mask.reshape(grid), full)
    comp_at = comp.ravel()[index]
    # components with more than one value: label each value's voxels inside that component
    order = np.lexsort((values, comp_at))
    c_s, v_s = comp_at[order], values[order]
    mixed = np.unique(c_s[1:][(c_s[1:] == c_s[:-1]) & (v_s[1:] != v_s[:-1])])
    out = comp_at.astype(np.int64) - 1
    if mixed.size:
        boxes = ndi.find_objects(comp)
        vals_grid = np.zeros(mask.size, np.int64)
        vals_grid[index] = values
        vals_grid = vals_grid.reshape(grid)
        next_id = n
        pos = np.full(mask.size, -1, np.int64)
        pos[index] = np.arange(index.size)
        pos = pos.reshape(grid)
        for c in mixed:
            box = boxes[c - 1]
            inside = comp[box] == c
            for v in np.unique(vals_grid[box][inside]):
                sub, m = ndi.label(inside & (vals_grid[box] == v), full)
                at = sub > 0
                out[pos[box][at]] = next_id + sub[at] - 1
                next_id += m
    _, dense = np.unique(out, return_inverse=True)
    return dense.reshape(-1)
