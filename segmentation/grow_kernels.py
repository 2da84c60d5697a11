"""numba kernels of the seeded grow: a competitive Dijkstra front on the voxel grid.

Every seed is a source at distance 0 carrying its label; a voxel takes the label of the source
with the cheapest path to it (Slicer's FastGrowCut is the special case with only the
intensity-difference term).  The cost of the step ``p → q`` for the label ``l`` that ``p``
carries is::

    step_len(p, q) * (w_edge * |I_p - I_q| + w_len + cost_l(q))        (sum form, GrowCut)

or, in the minimax form (a watershed flood), the highest ``relief(q) + cost_l(q)`` on the path.
``cost_l(q)`` comes from per-label tables ``(F, B)`` indexed by the voxel's ``F`` feature bins
(:mod:`.grow_features`: 0 inside the object's intensity bands, +inf outside, so an object
cannot claim a voxel unlike its seeds).  Costs depend on the label, which is why the heap holds
voxels with their tentative label rather than one distance per (voxel, label).

The priority queue is an indexed 8-ary min-heap of packed 64-bit entries, ``(distance bits <<
32) | voxel`` (a position per voxel for decrease-key; the heap array holds only the front and
grows by doubling): a float32 distance ≥ 0 orders like its bit pattern read as uint32, so the
heap compares plain integers held in one array, never reading the distance array, and ties are
broken by the voxel index (8 children per node, 64 bytes: 0.94–0.97× the front time of 4
children at 96³–160³, same labels and distances).  A pop walks the hole down to a leaf along
the smallest children and lets the last entry rise from there (Floyd's bottom-up deletion).
A popped voxel's neighbours are skipped before any cost is read when they already hold a
distance ≤ its own (every step costs ≥ 0; seeds and locked voxels hold distance 0) or when the
climb alone reaches their distance; voxels off the grid's border take their neighbours from flat offsets without bounds
checks.  In the ``"adaptive"`` front that test is one compare per neighbour whose outcome is
added to a count (the candidates listed without a branch), and only the listed ones are costed:
about half of a voxel's 26 neighbours pass it, in no order a branch predictor can learn, and the
mispredicted branches were ~30 % of the front on a 0.1 M-voxel volume (docs/grow.md, "Fixed
costs, third pass").  (A lazy heap — push again instead of decrease-key, skip stale entries — and a radix
heap were measured too and lost with 26 neighbours, where a voxel is improved ~3 times:
docs/grow.md.)

The same state serves a first grow (all distances infinite) and a re-grow after added strokes
(old distances kept, only the new seeds pushed).  Work is done in slices of ``max_pops`` pops so
the caller can report progress and honour ``cancel`` between them.

Arrays are flat (C order) over a 3D grid ``(A, B, C)`` of fewer than 2³² voxels; a 2D image is
``(1, H, W)``.
"""

from __future__ import annotations

import llvmlite.binding as _llvm
import numpy as np
from llvmlite import ir as _ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

LOCKED = np.uint8(0)   # voxel not grown into (outside the mask, or kept from existing labels)
FREE = np.uint8(1)     # voxel the front may claim
SEED = np.uint8(2)     # seed voxel: distance 0, label fixed

MAX_VOXELS = 2**32 - 1  # the voxel index is the low 32 bits of a heap entry
_LOW = np.uint64(0xFFFFFFFF)
_SHIFT = np.uint64(32)
# LLVM's prefetch intrinsic: named for an opaque pointer since LLVM 15, for i8* before (numba
# 0.59's llvmlite is LLVM 14)
_PREFETCH = "llvm.prefetch.p0" if _llvm.llvm_version_info[0] >= 15 else "llvm.prefetch.p0i8"


@intrinsic
def _prefetch(typingctx, arr, index):
    """Ask the CPU to bring ``arr[index]`` (the first element of that row of a C-contiguous
    array) into the caches, for reading; nothing is read, nothing can fault."""
    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        at = [args[1]] + [context.get_constant(types.intp, 0)] * (aryty.ndim - 1)
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary, at, wraparound=False)
        i8p = _ir.IntType(8).as_pointer()
        i32 = _ir.IntType(32)
        fn = cgutils.get_or_insert_function(
            builder.module, _ir.FunctionType(_ir.VoidType(), [i8p, i32, i32, i32]), _PREFETCH)
        # read (0), keep in all cache levels (3), data cache (1)
        builder.call(fn, [builder.bitcast(ptr, i8p), i32(0), i32(3), i32(1)])
        return context.get_dummy_value()
    return types.void(arr, index), codegen


def new_heap(n_voxels):
    """(heap, position) arrays of an empty heap over ``n_voxels`` voxels.  The heap holds only
    the front, so it starts at 1/16 of the grid and doubles when full (:func:`heap_push`)."""
    index_type = np.int32 if n_voxels < 2**31 - 1 else np.int64
    return np.empty(max(n_voxels // 16, 1024), np.uint64), np.full(n_voxels, -1, index_type)


@njit(cache=True, inline="always")
def _entry(bits, v):
    return (np.uint64(bits) << _SHIFT) | np.uint64(v)


@njit(cache=True)
def _sift_up(heap, pos, i, e):
    while i > 0:
        parent = (i - 1) >> 3
        up = heap[parent]
        if up <= e:
            break
        heap[i] = up
        pos[np.int64(up & _LOW)] = i
        i = parent
    heap[i] = e
    pos[np.int64(e & _LOW)] = i


@njit(cache=True)
def heap_push(heap, pos, size, v, bits):
    """Insert voxel ``v`` at distance bits ``bits``, or move it up (its distance fell);
    return the new size.  The heap array must have room (:func:`_room`)."""
    e = _entry(bits, v)
    i = pos[v]
    if i < 0:
        i = size
        size += 1
    _sift_up(heap, pos, i, e)
    return size


@njit(cache=True)
def _room(heap, size, more, limit):
    """``heap``, or a copy twice as big (at most ``limit``, the voxel count: no voxel is in the
    heap twice) when ``more`` entries might not fit."""
    if size + more <= heap.shape[0] or heap.shape[0] >= limit:
        return heap
    bigger = np.empty(min(max(2 * heap.shape[0], size + more), limit), np.uint64)
    bigger[:size] = heap[:size]
    return bigger


@njit(cache=True)
def heap_pop(heap, pos, size):
    """Remove the nearest voxel; return (voxel, new size)."""
    top = heap[0]
    v = np.int64(top & _LOW)
    pos[v] = -1
    size -= 1
    if size > 0:
        e = heap[size]
        i = 0
        while True:   # the hole goes down along the smallest children to a leaf
            first = 8 * i + 1
            if first >= size:
                break
            small = first
            sv = heap[first]
            last = min(first + 8, size)
            for c in range(first + 1, last):   # branches, not selects: at 256³ a mispredicted
                cv = heap[c]                        # branch still runs ahead to the next level's
                if cv < sv:                         # loads; selects wait for each compare
                    small = c                       # (front 1.15x slower there, 0.91-0.98x when
                    sv = cv                         # the heap fits the caches: docs/grow.md)
            heap[i] = sv
            pos[np.int64(sv & _LOW)] = i
            i = small
        _sift_up(heap, pos, i, e)   # then the last entry rises from there (usually not far)
    return v, size


@njit(cache=True)
def push_seeds(heap, pos, dbits, size, seed_index):
    """Push the voxels ``seed_index`` at their current distance; return (heap, new size)."""
    heap = _room(heap, size, seed_index.shape[0], pos.shape[0])
    for k in range(seed_index.shape[0]):
        v = seed_index[k]
        size = heap_push(heap, pos, size, v, dbits[v])
    return heap, size


@njit(cache=True, inline="always")
def _label_cost(bins, tables, lab, v):
    s = 0.0
    for f in range(bins.shape[1]):
        s -= tables[lab, f, bins[v, f]]
    return s


@njit(cache=True, inline="always")
def _interior(a, b, c, A, B, C):
    return 0 < a < A - 1 and 0 < b < B - 1 and 0 < c < C - 1


@njit(cache=True)
def _flat_offsets(offsets, B, C):
    flat = np.empty(offsets.shape[0], np.int64)
    for k in range(offsets.shape[0]):
        flat[k] = (offsets[k, 0] * B + offsets[k, 1]) * C + offsets[k, 2]
    return flat


@njit(cache=True)
def grow_front(shape, steps, image, relief, bins, tables, state, dist, dbits, label, heap,
               pos, size, w_edge, w_len, minimax, max_pops, barred=None):
    """Run the front for at most ``max_pops`` pops; return (heap, new heap size, voxels done).

    ``label`` holds label indices (0..K-1, -1 unknown) into ``tables``; ``state`` is LOCKED /
    FREE / SEED per voxel; ``dbits`` is ``dist`` viewed as uint32; ``steps`` are the step
    lengths along the three axes (spacing / min spacing).  With ``minimax`` the cost of a path
    is the highest ``relief[q] + cost_l(q)`` on it (a watershed flood) plus ``w_len`` per unit
    length; otherwise it is the sum over its steps of ``step * (w_edge * |I_p - I_q| + w_len +
    cost_l(q) + relief[q])``.  ``cost_l(q) = -Σ_f tables[l, f, bins[f, q]]``; an infinite cost
    keeps label ``l`` out of ``q``.  ``relief`` may be a single value (then unused in the sum
    form); ``image`` may be a single value in the minimax form (then never read).
    ``barred`` (optional, int32 per voxel): the one label index barred from each voxel (-1:
    none) — a front of that label never claims it nor passes through it (the editor's "cut
    from V": :func:`.grow.SeedGrower.grow`'s ``barrier``); left out, no voxel is barred and
    the branch is compiled away.
    """
    A, B, C = shape[0], shape[1], shape[2]
    strides = (B * C, C, 1)
    done = 0
    per_voxel = relief.shape[0] == state.shape[0]
    n_off = 6
    while size > 0 and done < max_pops:
        if size + n_off > heap.shape[0]:   # a pop makes at most n_off pushes
            heap = _room(heap, size, n_off, pos.shape[0])
        p, size = heap_pop(heap, pos, size)
        done += 1
        lp = label[p]
        dp = dist[p]
        a = p // (B * C)
        b = (p // C) % B
        c = p % C
        # the minimax flood has no intensity term: its callers pass a 1-element image
        ip = image[p] if not minimax else 0.0
        for axis in range(3):
            coord = a if axis == 0 else (b if axis == 1 else c)
            extent = A if axis == 0 else (B if axis == 1 else C)
            for sgn in (-1, 1):
                nc = coord + sgn
                if nc < 0 or nc >= extent:
                    continue
                q = p + sgn * strides[axis]
                dq = dist[q]
                if dq <= dp or state[q] != FREE:
                    continue  # every step costs ≥ 0: p cannot offer q less
                if barred is not None and barred[q] == lp:
                    continue  # q was cut from this label: it may not take q back
                u = _label_cost(bins, tables, lp, q)
                if minimax:
                    nd = np.float32(max(dp, relief[q] + u) + steps[axis] * w_len)
                else:
                    if per_voxel:  # the relief adds to the step cost too
                        u += relief[q]
                    nd = np.float32(dp + steps[axis] * (w_edge * abs(ip - image[q]) + w_len + u))
                if nd < dq:
                    dist[q] = nd
                    label[q] = lp
                    size = heap_push(heap, pos, size, q, dbits[q])
    return heap, size, done


def neighbour_offsets(spacing, connectivity=26):
    """(offsets ``(M, 3)`` int64, step lengths ``(M,)`` in units of the finest spacing).

    ``connectivity`` 6 (faces), 18 (+ edges) or 26 (+ corners; Slicer's FastGrowCut uses 26):
    diagonal steps let a front follow thin oblique structures (a grey-matter ribbon, a vessel)
    that a 6-connected path only reaches in staircases, each stair paying |ΔI| again.
    """
    sp = np.asarray(spacing, float)
    sp = sp / sp.min()
    offs = [(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)
            if 0 < abs(i) + abs(j) + abs(k) <= {6: 1, 18: 2, 26: 3}[connectivity]]
    offs = np.array(offs, np.int64)
    return offs, np.sqrt(((offs * sp) ** 2).sum(axis=1))


@njit(cache=True)
def grow_front_mixed(shape, offsets, lengths, ir, bins, tables, dist, dbits, ridge, label, heap,
                     pos, size, alpha, max_pops, barred=None):
    """The ``"adaptive"`` front: path cost = highest relief crossed + ``alpha`` · path sum.

    ``ir`` is ``(N, 2)`` float32: per voxel the smoothed intensity ``I`` and the ``relief``
    (side by side: one cache line per neighbour).  There is no state array: every voxel the
    front may not claim (seeds, locked voxels) must hold distance 0, which no step undercuts.
    ``ridge[v]`` holds the highest ``relief`` on the best path to ``v`` found so far and
    ``dist[v]`` its full cost (``dbits`` the same memory as uint32), so the cost of stepping
    ``p → q`` (one of ``offsets``, of length ``lengths[k]``) with the label ``l`` of ``p`` is
    ``dist[p] + max(0, relief[q] - ridge[p]) + alpha · length · (|I_p - I_q| + cost_l(q))``: a
    watershed flood (fronts wait at ridges) whose ties inside a basin are broken by the GrowCut
    path over intensity differences and the per-object model cost (``tables`` as in
    :func:`grow_front`, soft costs ≥ 0).  Non-decreasing along a path, so the front is a
    Dijkstra front like the others.  A seed (distance 0) starts its paths at ``ridge[seed]``:
    0 (its own relief not counted), or its relief where the caller set it so
    (``SeedGrower(seed_relief=True)``: a seed painted on an edge does not carry its label
    across that edge for free); every other voxel holds ``dist ≥ ridge``.  ``barred`` as in
    :func:`grow_front`.  Returns (heap, new heap size, voxels done); the heap array is a new
    one when it had to grow.
    """
    A, B, C = shape[0], shape[1], shape[2]
    flat = _flat_offsets(offsets, B, C)
    done = 0
    n_off = offsets.shape[0]
    cand = np.empty(n_off, np.int64)   # the neighbours of p that pass the lower-bound test
    cand_k = np.empty(n_off, np.int64)  # and their offsets
    steps = np.empty(n_off)            # alpha · length: the cost's own first product
    for k in range(n_off):
        steps[k] = alpha * lengths[k]
    while size > 0 and done < max_pops:
        if size + n_off > heap.shape[0]:   # a pop makes at most n_off pushes
            heap = _room(heap, size, n_off, pos.shape[0])
        p, size = heap_pop(heap, pos, size)
        done += 1
        if size > 0:   # the voxel popped next, most likely: its neighbourhood on its way in
            _prefetch_neighbourhood(heap, B, C, dist, ir, bins, ridge, label)
        lp = label[p]
        dp = dist[p]
        rp = ridge[p]
        if dp == 0.0:   # a seed: its path starts at its own ridge (0 unless seed_relief set it)
            dp = rp
        a = p // (B * C)
        b = (p // C) % B
        c = p % C
        ip = ir[p, 0]
        m = 0
        if _interior(a, b, c, A, B, C):
            for k in range(n_off):
                q = p + flat[k]
                m = _list_candidate(cand, cand_k, m, k, q, dp, rp, ip, ir[q, 0], ir[q, 1],
                                    dist[q], steps[k])
        else:
            for k in range(n_off):
                na = a + offsets[k, 0]
                nb = b + offsets[k, 1]
                nc = c + offsets[k, 2]
                if na < 0 or na >= A or nb < 0 or nb >= B or nc < 0 or nc >= C:
                    continue
                q = (na * B + nb) * C + nc
                m = _list_candidate(cand, cand_k, m, k, q, dp, rp, ip, ir[q, 0], ir[q, 1],
                                    dist[q], steps[k])
        for j in range(m):   # distinct voxels: costing one leaves the others' distances as read
            q = cand[j]
            if barred is not None and barred[q] == lp:
                continue   # q was cut from this label: it may not take q back
            dq = dist[q]
            rq = ir[q, 1]
            climb = rq - rp if rq > rp else 0.0
            nd = np.float32(dp + climb + steps[cand_k[j]]
                            * (abs(ip - ir[q, 0]) + _label_cost(bins, tables, lp, q)))
            if nd < dq:
                dist[q] = nd
                ridge[q] = rq if rq > rp else rp
                label[q] = lp
                size = heap_push(heap, pos, size, q, dbits[q])
    return heap, size, done


@njit(cache=True, inline="always")
def _prefetch_neighbourhood(heap, B, C, dist, ir, bins, ridge, label):
    """Prefetch what the front reads for the voxel now at the heap's top — the next pop unless
    the current voxel's pushes undercut it: its 9 rows of 3 neighbours in ``dist``, ``ir`` and
    ``bins``, its own ridge and label.  Only a hint (the results do not depend on it); at 160³
    the front waits on memory, and this overlaps the next voxel's misses with the current
    one's work (docs/grow.md, "Fixed costs, third pass")."""
    nxt = np.int64(heap[0] & _LOW)
    n = dist.shape[0]
    for da in (-1, 0, 1):
        for db in (-1, 0, 1):
            r = nxt + (da * B + db) * C
            if 0 <= r < n:
                _prefetch(dist, r)
                _prefetch(ir, r)
                _prefetch(bins, r)
    _prefetch(ridge, nxt)
    _prefetch(label, nxt)


@njit(cache=True, inline="always")
def _list_candidate(cand, cand_k, m, k, q, dp, rp, ip, iq, rq, dq, step):
    """List neighbour ``q`` (offset ``k``) at ``cand[m]`` and return ``m + 1`` when the climb
    and the path's intensity term alone leave room below its distance ``dq``, else ``m`` (the
    entry is then overwritten): written without a branch.  The step's cost is
    ``dp + climb + step · (|I_p - I_q| + cost_l(q))`` with ``cost_l ≥ 0`` (the same float64
    products and sums as the front's, each rounding monotone), so a neighbour at or below this
    bound cannot be improved by ``p``: at ``dq ≤ dp`` (seeds and locked voxels hold 0) or
    ``dp + climb ≥ dq`` — the tests the front made before — nor where ``|ΔI|`` already reaches
    ``dq``, which spares the model tables' reads for it."""
    climb = rq - rp if rq > rp else 0.0
    cand[m] = q
    cand_k[m] = k
    return m + (dp + climb + step * abs(ip - iq) < dq)


@njit(cache=True)
def smooth_sparse_rows(hist, weights):
    """Each row of ``hist`` (float64, ``(K, B)``, entries ≥ 0, mostly 0) correlated with the
    symmetric kernel ``weights[0..r]`` (centre first) and zero outside the row: what
    ``scipy.ndimage.gaussian_filter1d(hist, σ, axis=1, mode="constant")`` gives, bit for bit —
    the same products summed in scipy's order (centre, then the pairs ``(h[i-d] + h[i+d])·w[d]``
    from the farthest ``d`` in), with the zero terms left out (adding 0 to a sum ≥ 0 changes
    nothing).  A seed histogram holds a few dozen filled bins: the cost follows them, not the
    kernel's width (a noise step can be hundreds of bins).  The window's ends and the split at
    ``i`` move forward with ``i`` (not searched again per bin), and once one side of ``i`` is
    used up the other is added without comparing: half the time of the merge it replaced
    (``tests/segmentation/test_grow_fused.py`` keeps that form and compares the two)."""
    n_rows, n_bins = hist.shape
    r = weights.shape[0] - 1
    out = np.zeros_like(hist)
    nz = np.empty(n_bins, np.int64)
    for row in range(n_rows):
        h = hist[row]
        m = 0
        for b in range(n_bins):
            if h[b] != 0.0:
                nz[m] = b
                m += 1
        if m == 0:
            continue
        lo = 0   # first filled bin ≥ i - r
        hi = 0   # one past the last filled bin ≤ i + r
        mid = 0  # first filled bin ≥ i
        for i in range(n_bins):
            while lo < m and nz[lo] < i - r:
                lo += 1
            if hi < lo:
                hi = lo
            while hi < m and nz[hi] <= i + r:
                hi += 1
            if lo == hi:
                continue
            while mid < m and nz[mid] < i:
                mid += 1
            acc = h[i] * weights[0]
            left = lo          # filled bins left of i (lo .. mid-1), farthest first
            right = hi - 1     # filled bins right of i (down to first_right), farthest first
            first_right = mid + 1 if mid < m and nz[mid] == i else mid
            if first_right < lo:
                first_right = lo
            while left < mid and right >= first_right:
                dl = i - nz[left]
                dr = nz[right] - i
                if dl == dr:
                    acc += (h[i - dl] + h[i + dl]) * weights[dl]
                    left += 1
                    right -= 1
                elif dl > dr:
                    acc += (h[i - dl] + 0.0) * weights[dl]
                    left += 1
                else:
                    acc += (0.0 + h[i + dr]) * weights[dr]
                    right -= 1
            while left < mid:
                dl = i - nz[left]
                acc += (h[i - dl] + 0.0) * weights[dl]
                left += 1
            while right >= first_right:
                dr = nz[right] - i
                acc += (0.0 + h[i + dr]) * weights[dr]
                right -= 1
            out[row, i] = acc
    return out


@njit(cache=True)
def pair_margin(nll, objects, pair_weight, cap, free):
    """``margin[l, b] = min(max_k pair_weight[l, k] · max(nll[l, b] - nll[k, b], 0), cap)`` over
    the labels ``k`` in ``objects``, 0 for the labels where ``free`` is set: the pair-weighted
    margin of :func:`.grow_models.margin_tables` without its ``(K, K, B)`` temporaries (a
    maximum does not depend on the order it is taken in: the same numbers, bit for bit)."""
    n_labels, n_bins = nll.shape
    out = np.zeros((n_labels, n_bins))
    for lab in range(n_labels):
        if free[lab]:
            continue
        row = out[lab]
        for j in range(objects.shape[0]):
            k = objects[j]
            w = pair_weight[lab, k]
            for b in range(n_bins):
                d = nll[lab, b] - nll[k, b]
                if d > 0.0:
                    v = d * w
                    if v > row[b]:
                        row[b] = v
        for b in range(n_bins):
            if row[b] > cap:
                row[b] = cap
    return out


@njit(cache=True)
def add_wins(right, total, lab, weight, wins):
    """``right[:, lab[s]] += weight[s] · wins[:, s]`` and ``total[lab[s]] += weight[s]`` for
    every ``s`` in order: what ``np.add.at`` adds, in the same order, without its overhead."""
    for s in range(lab.shape[0]):
        col = lab[s]
        for k in range(right.shape[0]):
            right[k, col] += weight[s] * wins[k, s]
        total[col] += weight[s]


@njit(cache=True)
def add_fold_wins(right, total, nll, weights, bins_test, lab, weight):
    """One held-out fold of :func:`.grow_models.pair_reliability` in one pass: the score of
    every label at seed ``s`` is ``Σ_f weights[f] · nll[f, k, bins_test[f, s]]`` (summed from
    0 in the features' order, as the ``(K, S)`` array was), the seed's own label ``lab[s]``
    wins against ``k`` (1, ½ on a tie, 0), and ``right[k, lab[s]] += weight[s] · win``,
    ``total[lab[s]] += weight[s]`` in the seeds' order — the same sums as the gathered score
    arrays and :func:`add_wins`, bit for bit, without the temporaries."""
    n_feat, n_labels = nll.shape[0], nll.shape[1]
    score = np.empty(n_labels)
    for s in range(lab.shape[0]):
        for k in range(n_labels):
            acc = 0.0
            for f in range(n_feat):
                acc += weights[f] * nll[f, k, bins_test[f, s]]
            score[k] = acc
        col = lab[s]
        own = score[col]
        w = weight[s]
        for k in range(n_labels):
            win = (1.0 if own < score[k] else 0.0) + 0.5 * (1.0 if own == score[k] else 0.0)
            right[k, col] += w * win
        total[col] += w


@njit(cache=True)
def bin_index(flat, lo, width, n_bins, out):
    """``out[:] = clip((flat - lo) / width, 0, n_bins - 1).astype(uint8)`` in one pass, in the
    dtype of ``lo`` and ``width`` (the caller passes them as numpy's promotion gives the
    expression: float64 on numpy 2, float32 for a float32 ``flat`` on numpy 1's value-based
    casting), so each voxel gets the very bin the array expression gave."""
    top = n_bins - 1
    for i in range(flat.shape[0]):
        v = (flat[i] - lo) / width
        if v < 0:
            v = 0
        elif v > top:
            v = top
        out[i] = np.uint8(v)

