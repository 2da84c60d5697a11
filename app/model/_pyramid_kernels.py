"""The compiled kernel of :func:`tagcast.model.pyramid.downsample_labels` (numba): a slab of
compact IDs halved in one pass, where the numpy version makes three slab-sized scratch arrays
(the ranks, the 2×2×2 blocks, their maximum) — 7 CPU s of a scene's open for a 1 GB CT's
labels."""

from numba import njit


@njit(cache=True)
def halve_labels(slab, rank, inverse, out):
    """``out[i, j, k]`` = ``inverse`` of the highest ``rank`` among ``slab``'s voxels
    (2i…2i+1, 2j…2j+1, 2k…2k+1); voxels past an odd edge count as ID 0 (``rank[0]``)."""
    nx, ny, nz = slab.shape
    ox, oy, oz = out.shape
    r0 = rank[0]
    for i in range(ox):
        for j in range(oy):
            for k in range(oz):
                best = rank[slab[2 * i, 2 * j, 2 * k]]
                for d in range(1, 8):
                    x, y, z = 2 * i + (d >> 2), 2 * j + ((d >> 1) & 1), 2 * k + (d & 1)
                    r = rank[slab[x, y, z]] if x < nx and y < ny and z < nz else r0
                    if r > best:
                        best = r
                out[i, j, k] = inverse[best]
