"""``"adaptive-tight"``: the ``"adaptive"`` grow whose diagonal steps cannot cut a ridge's corner.

The adaptive front (:func:`.grow_kernels.grow_front_mixed`) is 26-connected: a step from ``p``
to a diagonal neighbour ``q`` pays only ``relief[q]``, whatever lies between them.  A ridge one
voxel thick that runs obliquely — an object's edge in a slice, a wall between two cells, the
edge across a thick slice's face — is closed to a 6-connected front but has diagonal gaps a
26-connected one walks through for free (two voxels meeting at a corner, both below the ridge,
with the ridge's voxels on the two other corners of the square).  Here a diagonal step costs
the relief of the lowest *staircase* around it as well: the step ``p → q`` along two axes
``i, j`` crosses ``max(relief[q], min(relief[p+e_i], relief[p+e_j]))``; along three axes the
least, over the six orders of the axes, of the larger relief of the staircase's two inner
voxels.  So a ridge that closes a region to 6-connected paths closes it to this front too,
while the front keeps the 26-neighbour step lengths (√2, √3 and their spacing-aware lengths)
and the |ΔI| path and model terms as they are.  Everything else is the adaptive grow voxel for
voxel; with ``connectivity=6`` there is no diagonal step, and it *is* the adaptive grow.

Why (docs/grow.md, "Diagonal steps that cut a ridge's corner"): on the seen cases the default
loses most to the 6-connected Sobel watershed after corrections (single lesions, the spine CT,
the nuclei), and the take of a corrective disc is 29-42 % of its error component against the
watershed's 80-89 %; a 6-connected adaptive front took 63-71 % there, but lost the thin oblique
structures (brain1 −0.154, MNI grey/white −0.092).  The corner rule asks whether the walls'
tightness, not the step lengths, is what the 6-connected front gained.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import grow_kernels as gk

BASE = "adaptive"


@njit(cache=True)
def staircases(offsets, B, C):
    """For each neighbour offset ``k`` its staircases: ``(first (M, 6), second (M, 6), n (M,))``,
    the flat offsets (in a grid of rows ``B``, columns ``C``) of the two inner voxels of each
    axis-by-axis path from ``p`` to ``p + offsets[k]`` (one voxel twice along two axes; none
    for a face step, ``n[k] = 0``)."""
    M = offsets.shape[0]
    first = np.zeros((M, 6), np.int64)
    second = np.zeros((M, 6), np.int64)
    n = np.zeros(M, np.int64)
    for k in range(M):
        unit = np.zeros((3, 3), np.int64)   # unit[i]: offset k's component along axis i alone
        axes = np.empty(3, np.int64)
        m = 0
        for i in range(3):
            if offsets[k, i] != 0:
                unit[i, i] = offsets[k, i]
                axes[m] = i
                m += 1
        if m < 2:
            continue
        for x in range(m):
            for y in range(m):
                if x == y:
                    continue
                i, j = axes[x], axes[y]
                a = unit[i]
                b = unit[i] + unit[j]
                first[k, n[k]] = (a[0] * B + a[1]) * C + a[2]
                second[k, n[k]] = ((b[0] * B + b[1]) * C + b[2]) if m == 3 else first[k, n[k]]
                n[k] += 1
    return first, second, n


@njit(cache=True, inline="always")
def _corner_relief(ir, p, k, rq, first, second, n):
    """``relief[q]`` raised to the lowest staircase's ridge around the step ``k`` from ``p``."""
    if n[k] == 0:
        return rq
    corner = np.inf
    for t in range(n[k]):
        r1 = ir[p + first[k, t], 1]
        r2 = ir[p + second[k, t], 1]
        s = r1 if r1 > r2 else r2
        if s < corner:
            corner = s
    return rq if rq > corner else np.float32(corner)


@njit(cache=True)
def grow_front_tight(shape, offsets, lengths, ir, bins, tables, dist, dbits, ridge, label, heap,
                     pos, size, alpha, max_pops):
    """:func:`.grow_kernels.grow_front_mixed` (the same arguments, returns and cost) with each
    diagonal step's relief raised to its lowest staircase's ridge (:func:`_corner_relief`)."""
    A, B, C = shape[0], shape[1], shape[2]
    flat = gk._flat_offsets(offsets, B, C)
    first, second, n_stairs = staircases(offsets, B, C)
    done = 0
    n_off = offsets.shape[0]
    cand = np.empty(n_off, np.int64)
    cand_k = np.empty(n_off, np.int64)
    steps = np.empty(n_off)
    for k in range(n_off):
        steps[k] = alpha * lengths[k]
    while size > 0 and done < max_pops:
        if size + n_off > heap.shape[0]:
            heap = gk._room(heap, size, n_off, pos.shape[0])
        p, size = gk.heap_pop(heap, pos, size)
        done += 1
        if size > 0:
            gk._prefetch_neighbourhood(heap, B, C, dist, ir, bins, ridge, label)
        lp = label[p]
        dp = dist[p]
        rp = ridge[p]
        if dp == 0.0:
            dp = rp
        a = p // (B * C)
        b = (p // C) % B
        c = p % C
        ip = ir[p, 0]
        m = 0
        # the lower bound uses relief[q] alone (the corner only raises it): still a bound
        if gk._interior(a, b, c, A, B, C):
            for k in range(n_off):
                q = p + flat[k]
                m = gk._list_candidate(cand, cand_k, m, k, q, dp, rp, ip, ir[q, 0], ir[q, 1],
                                       dist[q], steps[k])
        else:
            for k in range(n_off):
                na = a + offsets[k, 0]
                nb = b + offsets[k, 1]
                nc = c + offsets[k, 2]
                if na < 0 or na >= A or nb < 0 or nb >= B or nc < 0 or nc >= C:
                    continue
                q = (na * B + nb) * C + nc   # its staircases' voxels lie between p and q
                m = gk._list_candidate(cand, cand_k, m, k, q, dp, rp, ip, ir[q, 0], ir[q, 1],
                                       dist[q], steps[k])
        for j in range(m):
            q = cand[j]
            k = cand_k[j]
            dq = dist[q]
            rq = _corner_relief(ir, p, k, ir[q, 1], first, second, n_stairs)
            climb = rq - rp if rq > rp else 0.0
            nd = np.float32(dp + climb + steps[k]
                            * (abs(ip - ir[q, 0]) + gk._label_cost(bins, tables, lp, q)))
            if nd < dq:
                dist[q] = nd
                ridge[q] = rq if rq > rp else rp
                label[q] = lp
                size = gk.heap_push(heap, pos, size, q, dbits[q])
    return heap, size, done


class TightGrow:
    """The ``"adaptive-tight"`` grow body: one ``"adaptive"`` grower whose front is
    :func:`grow_front_tight`.

    ``grower_class`` is :class:`.grow.SeedGrower` (passed in: this module does not import
    :mod:`.grow`); ``options`` are the adaptive options (None ones left out)."""

    def __init__(self, grower_class, image, *, spacing=None, mask=None, options=None):
        opts = {k: v for k, v in (options or {}).items() if v is not None}
        self.base = grower_class(image, spacing=spacing, mask=mask, method=BASE, **opts)
        self.base.front_kernel = grow_front_tight

    @property
    def last_was_incremental(self):
        """Whether the last grow continued the previous front."""
        return self.base.last_was_incremental

    @property
    def connectivity(self):
        """The neighbourhood of the front."""
        return self.base.connectivity

    def reset_front(self):
        self.base.reset_front()

    def grow(self, seeds, values, existing, *, background=None, labels=None, overwrite=False,
             progress=None, cancel=None, model_only=()):
        """The adaptive grow of ``seeds`` on the tight front (``values`` and ``existing`` as
        :meth:`.grow.SeedGrower.grow` checked them; the other arguments are its own)."""
        return self.base.grow(seeds, background=background, labels=labels, overwrite=overwrite,
                              progress=progress, cancel=cancel, model_only=model_only)


def body_for(grower, image, *, spacing, mask, options):
    """The ``"adaptive-tight"`` body of ``grower`` (a :class:`.grow.SeedGrower`)."""
    return TightGrow(type(grower), image, spacing=spacing, mask=mask, options=options)
