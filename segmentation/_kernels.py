"""numba kernels for the hot loops (SOM, k-means rounds, Fisher sweep, majority vote, Sobel, stats).

All spatial kernels take 3D arrays; a 2D image is passed as shape ``(1, H, W)`` together with an
``is2d`` flag where the neighbourhood differs (diagonals, Sobel).  Label arrays use ``invalid``
(the largest value of their dtype) for voxels outside the mask: such voxels neither vote nor get
votes, and the k-means / Fisher kernels skip them.  ``cache=True`` keeps the compile cost to the
first run on a machine.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

_N_CHUNKS = 64  # k-means accumulates per chunk, then reduces: parallel without atomics


@njit(cache=True, nogil=True, inline="always")
def _sqdist(X, i, C, j):
    """Squared Euclidean distance between row ``i`` of ``X`` and row ``j`` of ``C``."""
    dist = 0.0
    for f in range(C.shape[1]):
        diff = X[i, f] - C[j, f]
        dist += diff * diff
    return dist


@njit(cache=True, nogil=True, inline="always")
def _nearest_row(X, i, centres):
    """(index, squared distance) of the row of ``centres`` nearest to row ``i`` of ``X``.

    One loop for the SOM's best-matching unit, its hit counts and the k-means assignment;
    ``inline="always"`` keeps it as fast as the hand-written copies it replaced.
    """
    best = 0
    bestd = np.inf
    for j in range(centres.shape[0]):
        dist = _sqdist(X, i, centres, j)
        if dist < bestd:
            bestd = dist
            best = j
    return best, bestd


# --------------------------------------------------------------------------------------------
# busyness factor (paper eq. 3)

@njit(cache=True, nogil=True, parallel=True)
def busyness(img, out, is2d):
    """DF = Σ |C − x_i| over the diagonal neighbours (4 in 2D, 8 corners in 3D); edge-clamped."""
    A, B, C = img.shape
    for t in prange(A * B):
        a = t // B
        b = t % B
        for c in range(C):
            v = img[a, b, c]
            s = 0.0
            if is2d:
                for db in (-1, 1):
                    bb = min(max(b + db, 0), B - 1)
                    for dc in (-1, 1):
                        cc = min(max(c + dc, 0), C - 1)
                        s += abs(v - img[a, bb, cc])
            else:
                for da in (-1, 1):
                    aa = min(max(a + da, 0), A - 1)
                    for db in (-1, 1):
                        bb = min(max(b + db, 0), B - 1)
                        for dc in (-1, 1):
                            cc = min(max(c + dc, 0), C - 1)
                            s += abs(v - img[aa, bb, cc])
            out[a, b, c] = s


# --------------------------------------------------------------------------------------------
# self-organising map (paper eq. 1, two-stage schedule)

@njit(cache=True, nogil=True)
def som_train(data, codebook, rows, cols, order, n1, lr_start, lr_end, lr2, radius0):
    """Train ``codebook`` (rows*cols, d) in place on ``data[order]``.

    Steps ``0..n1-1`` are stage 1: learning rate linear ``lr_start → lr_end``, neighbourhood radius
    linear ``radius0 → 1``.  The remaining steps are stage 2: rate ``lr2``, radius 1.  A node at
    lattice distance ``r < radius`` from the BMU moves by ``θ = exp(-r² / (2 (radius/2)²))``; with
    radius 1 only the BMU moves (the paper's "neighbourhood size 1").
    """
    n_nodes, d = codebook.shape
    n_steps = order.shape[0]
    for s in range(n_steps):
        x = data[order[s]]
        best, _ = _nearest_row(data, order[s], codebook)
        if s < n1:
            frac = s / max(n1 - 1, 1)
            lr = lr_start + (lr_end - lr_start) * frac
            radius = radius0 + (1.0 - radius0) * frac
        else:
            lr = lr2
            radius = 1.0
        br = best // cols
        bc = best % cols
        sig2 = 2.0 * (radius / 2.0) ** 2
        for j in range(n_nodes):
            jr = j // cols
            jc = j % cols
            r2 = (jr - br) ** 2 + (jc - bc) ** 2
            if r2 >= radius * radius and j != best:
                continue
            theta = np.exp(-r2 / sig2)
            for f in range(d):
                codebook[j, f] += theta * lr * (x[f] - codebook[j, f])


@njit(cache=True, nogil=True)
def som_hits(data, codebook):
    """(hits per node, mean quantisation error) of ``data`` rows against ``codebook``."""
    n_nodes, d = codebook.shape
    hits = np.zeros(n_nodes, np.int64)
    qe = 0.0
    for i in range(data.shape[0]):
        best, bestd = _nearest_row(data, i, codebook)
        hits[best] += 1
        qe += np.sqrt(bestd)
    return hits, qe / max(data.shape[0], 1)


# --------------------------------------------------------------------------------------------
# k-means

@njit(cache=True, nogil=True)
def _assign_chunk(X, valid, centres, labels, ch, step, sums, counts, inert):
    """Rows ch·step .. (ch+1)·step − 1 of :func:`kmeans_assign`, accumulated into chunk ch."""
    n, d = X.shape
    lo = ch * step
    hi = min(n, lo + step)
    for i in range(lo, hi):
        if not valid[i]:
            continue
        best, bestd = _nearest_row(X, i, centres)
        labels[i] = best
        counts[ch, best] += 1
        inert[ch] += bestd
        for f in range(d):
            sums[ch, best, f] += X[i, f]


@njit(cache=True, nogil=True, parallel=True)
def kmeans_assign(X, valid, centres, labels):
    """Assign every valid row to its nearest centre; return (sums (k,d), counts (k,), inertia)."""
    n, d = X.shape
    k = centres.shape[0]
    sums = np.zeros((_N_CHUNKS, k, d))
    counts = np.zeros((_N_CHUNKS, k), np.int64)
    inert = np.zeros(_N_CHUNKS)
    step = (n + _N_CHUNKS - 1) // _N_CHUNKS
    for ch in prange(_N_CHUNKS):
        _assign_chunk(X, valid, centres, labels, ch, step, sums, counts, inert)
    return sums.sum(axis=0), counts.sum(axis=0), inert.sum()


@njit(cache=True, nogil=True)
def kmeans_assign_serial(X, valid, centres, labels):
    """:func:`kmeans_assign` on one thread: the same labels, sums and counts bit for bit (the
    same chunks, summed in the same order); the inertia may differ in its last bits, as the
    parallel kernel's own does between thread counts (numba turns its final ``inert.sum()``
    into a per-thread reduction).  For samples, where starting the threads costs more than the
    work: under load the SOM phase's 196 parallel calls on 60 000 rows took 34 ms of wall time
    each where the work takes under 1 ms."""
    n, d = X.shape
    k = centres.shape[0]
    sums = np.zeros((_N_CHUNKS, k, d))
    counts = np.zeros((_N_CHUNKS, k), np.int64)
    inert = np.zeros(_N_CHUNKS)
    step = (n + _N_CHUNKS - 1) // _N_CHUNKS
    for ch in range(_N_CHUNKS):
        _assign_chunk(X, valid, centres, labels, ch, step, sums, counts, inert)
    return sums.sum(axis=0), counts.sum(axis=0), inert.sum()


@njit(cache=True, nogil=True, parallel=True)
def ambiguity(X, valid, centres, out):
    """out[i] = d1 / d2: distance to the nearest centre over distance to the second nearest."""
    n = X.shape[0]
    k = centres.shape[0]
    for i in prange(n):
        if not valid[i]:
            out[i] = 0.0
            continue
        d1 = np.inf
        d2 = np.inf
        for j in range(k):
            dist = _sqdist(X, i, centres, j)
            if dist < d1:
                d2 = d1
                d1 = dist
            elif dist < d2:
                d2 = dist
        out[i] = np.sqrt(d1 / d2) if d2 > 0 else 1.0


# --------------------------------------------------------------------------------------------
# Fisher discriminant refinement (paper eq. 4) with the closed-form ΔJ

@njit(cache=True, nogil=True)
def _g(var, reading):
    s = 0.0
    for f in range(var.shape[0]):
        s += var[f] * var[f] if reading == 0 else var[f]
    return s


@njit(cache=True, nogil=True)
def fisher_stats(X, labels, k, invalid):
    """Per-cluster counts n (k,), sums S (k,d) and sums of squares Q (k,d), float64."""
    n, d = X.shape
    cnt = np.zeros(k)
    S = np.zeros((k, d))
    Q = np.zeros((k, d))
    for i in range(n):
        c = labels[i]
        if c == invalid:
            continue
        cnt[c] += 1.0
        for f in range(d):
            x = X[i, f]
            S[c, f] += x
            Q[c, f] += x * x
    return cnt, S, Q


@njit(cache=True, nogil=True)
def fisher_j(cnt, S, Q, reading):
    """J of eq. 4 from cluster statistics (empty clusters are left out)."""
    k, d = S.shape
    P = 0.0
    M = np.zeros(d)
    D = 0.0
    kk = 0
    for c in range(k):
        if cnt[c] <= 0:
            continue
        kk += 1
        m = S[c] / cnt[c]
        v = Q[c] / cnt[c] - m * m
        P += (m * m).sum()
        M += m
        D += _g(v, reading)
    num = kk * P - (M * M).sum()
    return num / D if D > 0 else 0.0


@njit(cache=True, nogil=True)
def fisher_sweep(X, labels, cnt, S, Q, reading, min_size, cand, tol, invalid, lo, hi,
                 nearest_only):
    """Sequential sweep over rows ``lo..hi-1``: move a row to the cluster that raises J most, if any raises it.

    ``cnt, S, Q`` are updated in place.  ``cand[i]`` False skips row ``i`` (an empty ``cand`` = all rows).  A move out of
    cluster c is refused when it would leave fewer than ``min_size[c]`` members (the guard without
    which eq. 4 drains a cluster).  With ``nearest_only`` the only candidate target is the
    cluster whose current mean is nearest to the row (other than its own): eq. 4 alone happily
    dumps a bright outlier into the huge background cluster, whose statistics it barely moves.
    Returns (moves, J after the sweep).
    """
    n, d = X.shape
    k = cnt.shape[0]
    mean = np.zeros((k, d))
    gv = np.zeros(k)
    mm = np.zeros(k)
    M = np.zeros(d)
    P = 0.0
    D = 0.0
    kk = 0
    for c in range(k):
        if cnt[c] > 0:
            kk += 1
            for f in range(d):
                mean[c, f] = S[c, f] / cnt[c]
            v = Q[c] / cnt[c] - mean[c] * mean[c]
            gv[c] = _g(v, reading)
            mm[c] = (mean[c] * mean[c]).sum()
            M += mean[c]
            P += mm[c]
            D += gv[c]
    J = (kk * P - (M * M).sum()) / D if D > 0 else 0.0
    ma = np.zeros(d)
    mb = np.zeros(d)
    va = np.zeros(d)
    vb = np.zeros(d)
    moves = 0
    use_cand = cand.shape[0] == n
    for i in range(lo, hi):
        a = np.int64(labels[i])
        if a == invalid or (use_cand and not cand[i]):
            continue
        if cnt[a] - 1.0 < min_size[a] or cnt[a] < 2.0:
            continue
        na = cnt[a] - 1.0
        gva = 0.0
        mma = 0.0
        for f in range(d):
            x = X[i, f]
            ma[f] = (S[a, f] - x) / na
            va[f] = (Q[a, f] - x * x) / na - ma[f] * ma[f]
            mma += ma[f] * ma[f]
        gva = _g(va, reading)
        best_b = -1
        best_J = J * (1.0 + tol) if J > 0 else J + tol
        best_P = 0.0
        best_D = 0.0
        only = -1
        if nearest_only:
            bestd = np.inf
            for b in range(k):
                if b == a or cnt[b] <= 0:
                    continue
                dist = _sqdist(X, i, mean, b)
                if dist < bestd:
                    bestd = dist
                    only = b
        for b in range(k):
            if b == a or cnt[b] <= 0:
                continue  # empty clusters stay empty: J is defined over the present clusters
            if nearest_only and b != only:
                continue
            nb = cnt[b] + 1.0
            mmb = 0.0
            for f in range(d):
                x = X[i, f]
                mb[f] = (S[b, f] + x) / nb
                vb[f] = (Q[b, f] + x * x) / nb - mb[f] * mb[f]
                mmb += mb[f] * mb[f]
            gvb = _g(vb, reading)
            P2 = P - mm[a] - mm[b] + mma + mmb
            D2 = D - gv[a] - gv[b] + gva + gvb
            if D2 <= 0:
                continue
            M2 = 0.0
            for f in range(d):
                t = M[f] - mean[a, f] - mean[b, f] + ma[f] + mb[f]
                M2 += t * t
            J2 = (kk * P2 - M2) / D2
            if J2 > best_J:
                best_J = J2
                best_b = b
                best_P = P2
                best_D = D2
        if best_b < 0:
            continue
        b = best_b
        x0 = X[i]
        cnt[a] -= 1.0
        cnt[b] += 1.0
        for f in range(d):
            x = x0[f]
            S[a, f] -= x
            Q[a, f] -= x * x
            S[b, f] += x
            Q[b, f] += x * x
            M[f] -= mean[a, f] + mean[b, f]
            mean[a, f] = S[a, f] / cnt[a]
            mean[b, f] = S[b, f] / cnt[b]
            M[f] += mean[a, f] + mean[b, f]
        for c in (a, np.int64(b)):
            v = Q[c] / cnt[c] - mean[c] * mean[c]
            gv[c] = _g(v, reading)
            mm[c] = (mean[c] * mean[c]).sum()
        P = best_P
        D = best_D
        J = best_J
        labels[i] = b
        moves += 1
    return moves, J


# --------------------------------------------------------------------------------------------
# majority-vote recombination (paper §3.1.6, Fig. 11)

@njit(cache=True, nogil=True, parallel=True)
def majority_vote(lab, protect, out, nlab, invalid, min_votes, feats, centres, gate2):
    """One Jacobi pass: a voxel takes its neighbours' plurality label unless it is protected.

    With ``gate2 > 0`` the change also needs feature evidence: the voxel's squared distance
    (``feats[a, b, c]``, shape (A, B, C, d)) to the plurality label's centre must be at most
    ``gate2`` times that to its own label's centre (``centres`` (nlab, d)).

    Neighbours are the 8 in-plane ones when ``lab.shape[0] == 1`` (2D), else the 26 of 3D.
    The centre keeps its label when it ties with the plurality or the plurality has fewer than
    ``min_votes`` votes; among other ties the lowest label wins (deterministic).  Returns the
    number of voxels that changed.
    """
    A, B, C = lab.shape
    use_protect = protect.shape[0] == A
    changed = np.zeros(A * B, np.int64)
    for t in prange(A * B):
        a = t // B
        b = t % B
        counts = np.zeros(nlab, np.int32)
        for c in range(C):
            v = lab[a, b, c]
            if v == invalid or (use_protect and protect[a, b, c]):
                out[a, b, c] = v
                continue
            # fast path: inside a uniform region nothing can change
            uniform = True
            for da in range(-1, 2):
                aa = a + da
                if aa < 0 or aa >= A:
                    continue
                for db in range(-1, 2):
                    bb = b + db
                    if bb < 0 or bb >= B:
                        continue
                    for dc in range(-1, 2):
                        cc = c + dc
                        if cc < 0 or cc >= C:
                            continue
                        u = lab[aa, bb, cc]
                        if u != v and u != invalid:
                            uniform = False
                            break
                    if not uniform:
                        break
                if not uniform:
                    break
            if uniform:
                out[a, b, c] = v
                continue
            for da in range(-1, 2):
                aa = a + da
                if aa < 0 or aa >= A:
                    continue
                for db in range(-1, 2):
                    bb = b + db
                    if bb < 0 or bb >= B:
                        continue
                    for dc in range(-1, 2):
                        cc = c + dc
                        if cc < 0 or cc >= C or (da == 0 and db == 0 and dc == 0):
                            continue
                        u = lab[aa, bb, cc]
                        if u != invalid:
                            counts[u] += 1
            best = v
            bestn = counts[v]
            for u in range(nlab):
                if counts[u] > bestn:
                    bestn = counts[u]
                    best = u
            ok = best != v and bestn >= min_votes
            if ok and gate2 > 0:
                d_own = 0.0
                d_new = 0.0
                for f in range(feats.shape[3]):
                    x = feats[a, b, c, f]
                    d_own += (x - centres[v, f]) ** 2
                    d_new += (x - centres[best, f]) ** 2
                ok = d_new <= gate2 * d_own
            if ok:
                out[a, b, c] = best
                changed[t] += 1
            else:
                out[a, b, c] = v
            # reset only what was touched (cheaper than zeroing nlab entries when nlab is large)
            for da in range(-1, 2):
                aa = a + da
                if aa < 0 or aa >= A:
                    continue
                for db in range(-1, 2):
                    bb = b + db
                    if bb < 0 or bb >= B:
                        continue
                    for dc in range(-1, 2):
                        cc = c + dc
                        if cc < 0 or cc >= C:
                            continue
                        u = lab[aa, bb, cc]
                        if u != invalid:
                            counts[u] = 0
    return changed.sum()


# --------------------------------------------------------------------------------------------
# Sobel gradient (paper eqs. 5–8) with direction codes for non-maximum suppression

@njit(cache=True, nogil=True, parallel=True)
def sobel_gradient(img, mag, code, is2d):
    """Sobel magnitude ``G`` (eq. 7) and the gradient direction quantised to a neighbour offset.

    ``code = (di+1)*9 + (dj+1)*3 + (dk+1)`` with ``d* ∈ {-1, 0, 1}``: a component is kept when it
    is at least tan(22.5°) of the largest one (eq. 8's angle, rounded to the lattice).
    """
    A, B, C = img.shape
    w = np.array([1.0, 2.0, 1.0])
    for t in prange(A * B):
        a = t // B
        b = t % B
        for c in range(C):
            ga = 0.0
            gb = 0.0
            gc = 0.0
            if is2d:
                for i in range(3):
                    bb = min(max(b + i - 1, 0), B - 1)
                    for j in range(3):
                        cc = min(max(c + j - 1, 0), C - 1)
                        v = img[a, bb, cc]
                        gb += (i - 1) * w[j] * v
                        gc += (j - 1) * w[i] * v
            else:
                for h in range(3):
                    aa = min(max(a + h - 1, 0), A - 1)
                    for i in range(3):
                        bb = min(max(b + i - 1, 0), B - 1)
                        for j in range(3):
                            cc = min(max(c + j - 1, 0), C - 1)
                            v = img[aa, bb, cc]
                            ga += (h - 1) * w[i] * w[j] * v
                            gb += (i - 1) * w[h] * w[j] * v
                            gc += (j - 1) * w[h] * w[i] * v
            g = np.sqrt(ga * ga + gb * gb + gc * gc)
            mag[a, b, c] = g
            top = max(abs(ga), max(abs(gb), abs(gc)))
            if top <= 0:
                code[a, b, c] = 13
                continue
            lim = 0.41421356 * top
            da = 0 if abs(ga) < lim else (1 if ga > 0 else -1)
            db = 0 if abs(gb) < lim else (1 if gb > 0 else -1)
            dc = 0 if abs(gc) < lim else (1 if gc > 0 else -1)
            code[a, b, c] = (da + 1) * 9 + (db + 1) * 3 + (dc + 1)


@njit(cache=True, nogil=True, parallel=True)
def nonmax_edges(mag, code, thr, out):
    """Thin edges: above ``thr`` and a maximum of ``mag`` along the quantised gradient direction."""
    A, B, C = mag.shape
    for t in prange(A * B):
        a = t // B
        b = t % B
        for c in range(C):
            g = mag[a, b, c]
            if g <= thr:
                out[a, b, c] = False
                continue
            k = code[a, b, c]
            da = k // 9 - 1
            db = (k // 3) % 3 - 1
            dc = k % 3 - 1
            ok = True
            aa, bb, cc = a + da, b + db, c + dc
            if 0 <= aa < A and 0 <= bb < B and 0 <= cc < C and mag[aa, bb, cc] > g:
                ok = False
            aa, bb, cc = a - da, b - db, c - dc
            if 0 <= aa < A and 0 <= bb < B and 0 <= cc < C and mag[aa, bb, cc] >= g:
                ok = False
            out[a, b, c] = ok


# --------------------------------------------------------------------------------------------
# object table

@njit(cache=True, nogil=True)
def object_stats(lab, img, nlab):
    """One pass: counts, coordinate sums (3), intensity sums, bbox min/max (3 each) per label."""
    A, B, C = lab.shape
    cnt = np.zeros(nlab, np.int64)
    csum = np.zeros((nlab, 3))
    isum = np.zeros(nlab)
    lo = np.full((nlab, 3), np.iinfo(np.int64).max, np.int64)
    hi = np.full((nlab, 3), -1, np.int64)
    for a in range(A):
        for b in range(B):
            for c in range(C):
                u = lab[a, b, c]
                if u >= nlab:
                    continue
                cnt[u] += 1
                csum[u, 0] += a
                csum[u, 1] += b
                csum[u, 2] += c
                isum[u] += img[a, b, c]
                if a < lo[u, 0]:
                    lo[u, 0] = a
                if b < lo[u, 1]:
                    lo[u, 1] = b
                if c < lo[u, 2]:
                    lo[u, 2] = c
                if a > hi[u, 0]:
                    hi[u, 0] = a
                if b > hi[u, 1]:
                    hi[u, 1] = b
                if c > hi[u, 2]:
                    hi[u, 2] = c
    return cnt, csum, isum, lo, hi


@njit(cache=True, nogil=True)
def delta_j(cnt, S, Q, x, a, b, reading):
    """Closed-form J after moving one row ``x`` from cluster ``a`` to ``b`` (O(k·d))."""
    k, d = S.shape
    cnt2 = cnt.copy()
    S2 = S.copy()
    Q2 = Q.copy()
    cnt2[a] -= 1.0
    cnt2[b] += 1.0
    for f in range(d):
        S2[a, f] -= x[f]
        S2[b, f] += x[f]
        Q2[a, f] -= x[f] * x[f]
        Q2[b, f] += x[f] * x[f]
    return fisher_j(cnt2, S2, Q2, reading) - fisher_j(cnt, S, Q, reading)


# --------------------------------------------------------------------------------------------
# thread safety of the parallel kernels
#
# numba's ``workqueue`` threading layer (the fallback when neither OpenMP nor TBB loads) is not
# thread-safe: two Python threads inside parallel kernels at once abort the whole process
# ("Terminating: Nested parallel kernel launch detected, the workqueue threading layer does not
# supported nested parallelism" / a hard crash).  The viewer segments a slice preview while a
# volume run may be going, so every parallel kernel goes through one lock under that layer.
# OpenMP and TBB are safe and skip the lock.  The layer is only known after the first parallel
# call; until then calls are serialised (two first calls at once are the dangerous case too).

import functools  # noqa: E402
import threading  # noqa: E402

import numba  # noqa: E402

PARALLEL_LOCK = threading.RLock()
_layer: str | None = None


def parallel_calls_need_lock() -> bool:
    """True when parallel kernels must not run concurrently (workqueue layer, or not yet known)."""
    global _layer
    if _layer is None:
        try:
            _layer = numba.threading_layer()
        except ValueError:  # no parallel kernel has run yet in this process
            return True
    return _layer == "workqueue"


def _serialised(kernel):
    @functools.wraps(kernel)
    def call(*args):
        if parallel_calls_need_lock():
            with PARALLEL_LOCK:
                return kernel(*args)
        return kernel(*args)

    call.kernel = kernel  # the numba dispatcher itself
    return call


busyness = _serialised(busyness)
kmeans_assign = _serialised(kmeans_assign)
ambiguity = _serialised(ambiguity)
majority_vote = _serialised(majority_vote)
sobel_gradient = _serialised(sobel_gradient)
nonmax_edges = _serialised(nonmax_edges)
