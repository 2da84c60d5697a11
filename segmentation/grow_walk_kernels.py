"""The numba kernels of the ``"adaptive-walk"`` band walk (:mod:`.grow_walk`): one label's
random-walker system on a box, and its Jacobi-preconditioned conjugate gradients in steps.

The conjugate-gradient loop is the one session 10's ``_pcg`` ran, with its vector operations
fused into three passes per iteration and each sum accumulated in the same order (row by row),
and it can stop after a number of iterations and go on where it stopped (so the caller can ask
``cancel()`` in between): a system is solved bit for bit as ``_pcg`` solved it
(``tests/segmentation/test_grow_walk_local.py`` checks it against a copy of ``_pcg``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: the solver's state between steps: [rz, |r|², |b|, iterations run, done]
STATE = 5


@njit(cache=True)
def walk_system(shape, inside, lab, inten, value, inv_scale2, origin, full):
    """The walker's system for label ``value`` on the ``inside`` voxels of a box (flat, C
    order; the box starts at ``origin`` of a volume of shape ``full``): per unknown its flat
    index in the volume, its 6 neighbours among the unknowns with their edge weights, its
    degree, the pull of fixed neighbours of that label, and the flood's indicator.  An edge
    between two unknowns is weighed once (from its lower voxel; the upper one reads it).  A
    missing neighbour is row ``k`` with weight 0: the start has ``k + 1`` entries, the last 0,
    and every vector the solver multiplies keeps it 0 (``acc - 0 * 0`` is ``acc``: the same sums
    as with a test per neighbour, without the branch)."""
    n = inside.size
    pos = np.full(n, -1, np.int64)
    k = 0
    for i in range(n):
        if inside[i]:
            pos[i] = k
            k += 1
    nb = np.full((k, 6), k, np.int32)      # k: no neighbour (a row whose value stays 0)
    wt = np.zeros((k, 6))
    deg = np.zeros(k)
    rhs = np.zeros(k)
    start = np.zeros(k + 1)
    unknown = np.empty(k, np.int64)
    s1, s2 = shape[1] * shape[2], shape[2]
    for i in range(n):
        u = pos[i]
        if u < 0:
            continue
        z, rem = divmod(i, s1)
        y, x = divmod(rem, s2)
        unknown[u] = ((z + origin[0]) * full[1] + y + origin[1]) * full[2] + x + origin[2]
        if lab[i] == value:
            start[u] = 1.0
        for d in range(6):
            axis, step = d // 2, 1 if d % 2 else -1
            c = (z, y, x)[axis] + step
            if c < 0 or c >= shape[axis]:
                continue
            j = i + step * (s1, s2, 1)[axis]
            if lab[j] < 0:
                continue            # unlabelled voxels do not conduct
            if step < 0 and pos[j] >= 0:
                w = wt[pos[j], d + 1]   # this edge's weight, computed from j's side: the same
            else:                       # bits, since (a - b)² = (b - a)² exactly
                diff = inten[i] - inten[j]
                w = np.exp(-diff * diff * inv_scale2) + 1e-6
            deg[u] += w
            if pos[j] >= 0:
                nb[u, d] = pos[j]
                wt[u, d] = w
            elif lab[j] == value:
                rhs[u] += w
    return unknown, nb, wt, deg, rhs, start


# An unknown with no conducting neighbour (degree 0: its six neighbours unlabelled, e.g. an
# accepted object's locked voxels) has no edge and no pull: its row is 0 = 0, decoupled from the
# rest.  Its preconditioner step is 0, so it cannot turn its label's whole system into nan (it did
# until session 12: r / 0 poisoned every dot product, and the walk's vote never picks nan, so that
# label lost every band voxel); _solve_label gives it no vote.  error_model="numpy" stays for any
# other 0 / 0, which gives nan rather than raising ZeroDivisionError in a live grow.
@njit(cache=True, error_model="numpy")
def _times(nb, wt, deg, x, out, dot):
    """``out = A x`` on the ``deg.size`` rows (``x[deg.size]`` is 0); returns
    ``sum(dot * out)`` (row order)."""
    acc_dot = 0.0
    for u in range(deg.size):
        acc = deg[u] * x[u]
        for d in range(6):
            acc -= wt[u, d] * x[nb[u, d]]
        out[u] = acc
        acc_dot += dot[u] * acc
    return acc_dot


@njit(cache=True, error_model="numpy")
def pcg_steps(nb, wt, deg, rhs, x, work, state, tol, maxiter, steps):
    """Jacobi-PCG on ``x[:n]`` (in place; its start on the first call; ``x[n]`` is 0, n =
    ``deg.size``), at most ``steps`` iterations this call; ``work`` (4, n + 1, zeros) and
    ``state`` (:data:`STATE`, zeros before the first call) carry it to the next.  Returns
    whether it has finished (converged or ``maxiter``)."""
    r, z, p, ax = work[0], work[1], work[2], work[3]
    n = deg.size
    if state[4] > 0.0:
        return True
    if state[3] == 0.0 and state[2] == 0.0:          # the first call: r, z, p from x
        bb = 0.0
        for u in range(n):
            bb += rhs[u] * rhs[u]
        state[2] = np.sqrt(bb)
        if state[2] == 0.0:
            x[:] = 0.0
            state[4] = 1.0
            return True
        _times(nb, wt, deg, x, ax, x)
        rz, rr = 0.0, 0.0
        for u in range(n):
            r[u] = rhs[u] - ax[u]
            z[u] = r[u] / deg[u] if deg[u] > 0.0 else 0.0
            p[u] = z[u]
            rz += r[u] * z[u]
            rr += r[u] * r[u]
        state[0], state[1] = rz, rr
    rz, rr, bnorm, it = state[0], state[1], state[2], int(state[3])
    for _ in range(steps):
        if it >= maxiter or np.sqrt(rr) <= tol * bnorm:
            state[4] = 1.0
            break
        it += 1
        alpha = rz / _times(nb, wt, deg, p, ax, p)
        rz_new, rr = 0.0, 0.0
        for u in range(n):
            x[u] += alpha * p[u]
            r[u] -= alpha * ax[u]
            z[u] = r[u] / deg[u] if deg[u] > 0.0 else 0.0
            rz_new += r[u] * z[u]
            rr += r[u] * r[u]
        beta = rz_new / rz
        for u in range(n):
            p[u] = z[u] + beta * p[u]
        rz = rz_new
    else:
        if it >= maxiter or np.sqrt(rr) <= tol * bnorm:
            state[4] = 1.0
    state[0], state[1], state[3] = rz, rr, float(it)
    return state[4] > 0.0


@njit(cache=True)
def vote(best_p, best_l, at, prob, value):
    """Give voxel ``at[i]`` label ``value`` where ``prob[i]`` beats its best so far (``at``
    distinct): the labels' votes, taken in ascending label order, make the lowest label win a
    tie."""
    for i in range(at.size):
        a = at[i]
        if prob[i] > best_p[a]:
            best_p[a] = prob[i]
            best_l[a] = value


_warm = False


def warm() -> None:
    """Compile (or load from numba's cache) the kernels for the types a grower's walk passes,
    on a two-voxel system: a grower calls it on its first grow whatever the seeds, so the first
    grow's "compiling kernels" note (:data:`tagcast.cli.compile_notice.GROW_KERNELS`, which
    lists these) is true even where fewer than three objects are seeded and no walk runs."""
    global _warm
    if _warm:
        return
    shape = np.array([1, 1, 2], np.int64)
    unknown, nb, wt, deg, rhs, x = walk_system(
        shape, np.array([True, False]), np.array([0, 0], np.int32), np.zeros(2, np.float32), 0,
        1.0, np.zeros(3, np.int64), shape)
    pcg_steps(nb, wt, deg, rhs, x, np.zeros((4, x.size)), np.zeros(STATE), 1e-3, 300, 25)
    vote(np.full(2, -1.0), np.zeros(2, np.int32), unknown, x[:-1], 0)
    _warm = True
