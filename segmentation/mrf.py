"""Phase 1.6 option: a Potts Markov random field refinement (ICM / HMRF-EM), ours.

The paper's majority vote looks only at the labels.  The Potts model weighs both: each voxel i
with features x_i takes the label c that minimises

    E_i(c) = Σ_f (x_if − μ_cf)² / (2 σ²_cf) + Σ_f log σ_cf  +  β · #(neighbours whose label ≠ c)

(8 neighbours in 2D, 26 in 3D; neighbours outside the region do not count), so a voxel whose
intensity clearly belongs to its own cluster keeps it against a few disagreeing neighbours,
while noise voxels near the decision boundary follow their neighbourhood.  Iterated
conditional modes (Besag 1986) lower the total energy

    E = Σ_i [data term of its label] + β · Σ_{neighbour pairs} [labels differ]

with every update; the voxels are visited in 8 (3D) or 4 (2D) parity classes, each class in
parallel — two voxels of one class are never neighbours, so the parallel update is exactly a
sequential one and E never rises.  After each pass the cluster means and variances are
re-estimated from the labels (the EM step of an HMRF-EM in the spirit of FSL FAST, Zhang,
Brady & Smith 2001).

>>> import numpy as np
>>> lab = np.zeros((1, 20, 20), np.uint8); lab[0, :, 10:] = 1
>>> x = np.where(lab == 1, 1.0, -1.0).astype(np.float32)[..., None]
>>> noisy = lab.copy(); noisy[0, 5, 5] = 1; noisy[0, 12, 15] = 0
>>> out, info = potts_icm(x, noisy, k=2, beta=0.5, iterations=3, track_energy=True)
>>> int((out != lab).sum()), info["energy"][-1] <= info["energy"][0]
(0, True)
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from . import _kernels
from .errors import Cancelled, SegmentationError

_VAR_FLOOR = 1e-4  # (0.01 of the [-1, 1] feature range)²: a near-constant cluster must not
# claim every voxel that lands exactly on its centre with an unbounded data term


@njit(cache=True, nogil=True)
def _best_label(X, a, b, c, v, counts, n_nb, mu, inv2var, logsd, beta):
    """The label of least energy at (a, b, c) given its neighbours' label counts (ties keep v)."""
    k, d = mu.shape
    best = v
    best_e = 1e300
    for j in range(k):
        e = logsd[j] + beta * (n_nb - counts[j])
        for f in range(d):
            r = X[a, b, c, f] - mu[j, f]
            e += r * r * inv2var[j, f]
        if j == v:
            e -= 1e-9  # a tie keeps the current label
        if e < best_e:
            best_e = e
            best = j
    return best


@njit(cache=True, nogil=True)
def _count_clamped(lab, a, b, c, invalid, k, counts):
    """counts[u] = neighbours of (a, b, c) labelled u < k (none outside the array or invalid);
    returns their total."""
    A, B, C = lab.shape
    for j in range(k):
        counts[j] = 0
    n_nb = 0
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
                if u != invalid and u < k:
                    counts[u] += 1
                    n_nb += 1
    return n_nb


# Up to _ROW_MAX_K labels a class is updated row by row with loops over the whole row that LLVM
# vectorises: per label, the neighbour counts of the 3×3 columns (planes a±1, rows b±1), then
# every voxel's count (three columns, less itself) and energy, and only the voxels of the class
# are written.  The counts are the same integers and each energy the same float64 expression in
# the same order as in the voxel-by-voxel update (kept for more labels), so the labels are the
# same; the other half of the row's energies are computed and dropped (cheaper than a gather).
_ROW_MAX_K = 16


@njit(cache=True, nogil=True)
def _column_counts(lab, a, b, invalid, cols):
    """cols[j, c + 1] = voxels labelled j (≠ invalid) in column c of the 3×3 rows around (a, b)
    (rows outside the array do not count); cols[:, 0] and cols[:, C + 1] stay 0."""
    A, B, C = lab.shape
    k = cols.shape[0]
    cols[:] = 0
    for aa in range(max(a - 1, 0), min(a + 2, A)):
        for bb in range(max(b - 1, 0), min(b + 2, B)):
            row = lab[aa, bb]
            for j in range(k):
                if j == invalid:
                    continue
                cj = cols[j]
                for c in range(C):
                    cj[c + 1] += 1 if row[c] == j else 0


@njit(cache=True, nogil=True)
def _row_best(X, lab, a, b, invalid, mu, inv2var, logsd, beta, cols, n_nb, best, best_e, e):
    """best[c] = the label of least energy of voxel (a, b, c), for every c of the row (each
    loop runs along the row so that it vectorises; the energy's terms add in the voxel
    update's order)."""
    C = lab.shape[2]
    k, d = mu.shape
    own = lab[a, b]
    x = X[a, b]
    for c in range(C):
        n_nb[c] = 0 - (1 if (own[c] < k and own[c] != invalid) else 0)
        best[c] = own[c]
        best_e[c] = 1e300
    for j in range(k):
        cj = cols[j]
        for c in range(C):
            n_nb[c] += cj[c] + cj[c + 1] + cj[c + 2]
    for j in range(k):
        cj = cols[j]
        lj = logsd[j]
        for c in range(C):
            cnt = np.int64(cj[c] + cj[c + 1] + cj[c + 2]) - (1 if own[c] == j else 0)
            e[c] = lj + beta * (n_nb[c] - cnt)
        for f in range(d):
            m = mu[j, f]
            w = inv2var[j, f]
            for c in range(C):
                r = x[c, f] - m
                e[c] += r * r * w
        for c in range(C):
            ec = e[c] - 1e-9 if own[c] == j else e[c]  # a tie keeps the current label
            take = ec < best_e[c]
            best_e[c] = ec if take else best_e[c]
            best[c] = j if take else best[c]


@njit(cache=True, nogil=True)
def _update_row(X, lab, protect, invalid, mu, inv2var, logsd, beta, a, b, pc, counted, cols,
                counts, n_nb, best, best_e, e):
    """Update the voxels (a, b, c ≡ pc mod 2) of one row in place; returns changes.  With
    ``counted`` ``cols`` already holds the row's column counts; they are kept current."""
    A, B, C = lab.shape
    k = mu.shape[0]
    rows = k <= _ROW_MAX_K
    use_protect = protect.shape[0] == A
    if rows:
        if not counted:
            _column_counts(lab, a, b, invalid, cols)
        _row_best(X, lab, a, b, invalid, mu, inv2var, logsd, beta, cols, n_nb, best, best_e, e)
    n = 0
    for c in range(pc, C, 2):
        v = lab[a, b, c]
        if v == invalid or (use_protect and protect[a, b, c]):
            continue
        if rows:
            new = best[c]
        else:
            m = _count_clamped(lab, a, b, c, invalid, k, counts)
            new = _best_label(X, a, b, c, v, counts, m, mu, inv2var, logsd, beta)
        if new != v:
            lab[a, b, c] = new
            n += 1
            if rows:
                if v < k:
                    cols[v, c + 1] -= 1
                if new != invalid:
                    cols[new, c + 1] += 1
    return n


@njit(cache=True, nogil=True, parallel=True)
def _icm_classes(X, lab, protect, invalid, mu, inv2var, logsd, beta, pa, pb, pcs, step_a):
    """Update the parity classes (pa, pb, pc) for pc in ``pcs`` (in that order) in place;
    returns changes.  Two classes that differ only in pc can go row by row, one after the other
    on the same row: a row's neighbour rows (a±1 or b±1) are in neither class, so the second
    class sees the same labels as after the whole first class."""
    A, B, C = lab.shape
    k, d = mu.shape
    rows_a = (A - pa + step_a - 1) // step_a
    rows_b = (B - pb + 1) // 2
    n_rows = rows_a * rows_b
    n_tasks = min(n_rows, 256)
    changed = np.zeros(max(n_tasks, 1), np.int64)
    for task in prange(n_tasks):
        counts = np.zeros(k, np.int64)
        cols = np.zeros((min(k, _ROW_MAX_K), C + 2), np.int32)
        n_nb = np.empty(C, np.int64)
        best = np.empty(C, np.uint8)
        best_e = np.empty(C, np.float64)
        e = np.empty(C, np.float64)
        for t in range(task * n_rows // n_tasks, (task + 1) * n_rows // n_tasks):
            a = pa + step_a * (t // rows_b)
            b = pb + 2 * (t % rows_b)
            for i in range(len(pcs)):
                changed[task] += _update_row(X, lab, protect, invalid, mu, inv2var, logsd, beta,
                                             a, b, pcs[i], i > 0, cols, counts, n_nb, best,
                                             best_e, e)
    return changed.sum()


@njit(cache=True, nogil=True, parallel=True)
def _icm_classes_rows(X, lab, protect, invalid, mu, inv2var, logsd, beta, pa, pb, pcs, a0, a1,
                      b0, b1):
    """:func:`_icm_classes` (step 2) on the rows (a, b) with a0 <= a < a1, b0 <= b < b1 only
    (the chunked engine's Potts blocks: a class pair's rows far from the block's core cannot
    reach it within the pass); every row's neighbours are read in the whole array, so each
    updated voxel gets what the whole-array call gives it.  Returns changes."""
    A, B, C = lab.shape
    k, d = mu.shape
    a0 += (pa - a0) % 2                    # the first row of the class at or after a0, b0
    b0 += (pb - b0) % 2
    rows_a = max(0, (min(a1, A) - a0 + 1) // 2)
    rows_b = max(0, (min(b1, B) - b0 + 1) // 2)
    n_rows = rows_a * rows_b
    n_tasks = min(n_rows, 256)
    changed = np.zeros(max(n_tasks, 1), np.int64)
    for task in prange(n_tasks):
        counts = np.zeros(k, np.int64)
        cols = np.zeros((min(k, _ROW_MAX_K), C + 2), np.int32)
        n_nb = np.empty(C, np.int64)
        best = np.empty(C, np.uint8)
        best_e = np.empty(C, np.float64)
        e = np.empty(C, np.float64)
        for t in range(task * n_rows // n_tasks, (task + 1) * n_rows // n_tasks):
            a = a0 + 2 * (t // rows_b)
            b = b0 + 2 * (t % rows_b)
            for i in range(len(pcs)):
                changed[task] += _update_row(X, lab, protect, invalid, mu, inv2var, logsd, beta,
                                             a, b, pcs[i], i > 0, cols, counts, n_nb, best,
                                             best_e, e)
    return changed.sum()


def _icm_colour(X, lab, protect, invalid, mu, inv2var, logsd, beta, pa, pb, pc, step_a):
    """Update every voxel of one parity class (pa, pb, pc) in place; returns changes."""
    return _icm_classes(X, lab, protect, invalid, mu, inv2var, logsd, beta, pa, pb,
                        np.array([pc]), step_a)


@njit(cache=True, nogil=True)
def _energy(X, lab, invalid, mu, inv2var, logsd, beta):
    """Total Potts energy: data terms plus β per unordered pair of differing neighbours."""
    A, B, C = lab.shape
    k, d = mu.shape
    counts = np.zeros(k, np.int64)
    data = 0.0
    pairs = 0
    for a in range(A):
        for b in range(B):
            for c in range(C):
                v = lab[a, b, c]
                if v == invalid or v >= k:
                    continue
                e = logsd[v]
                for f in range(d):
                    r = X[a, b, c, f] - mu[v, f]
                    e += r * r * inv2var[v, f]
                data += e
                # valid neighbours with another label (the ICM update's own neighbour count)
                pairs += _count_clamped(lab, a, b, c, invalid, k, counts) - counts[v]
    return data + beta * pairs / 2.0


@njit(cache=True, nogil=True)
def _class_stats(X, lab, invalid, k):
    """Per-label voxel count, sum and sum of squares of the features."""
    A, B, C = lab.shape
    d = X.shape[3]
    cnt = np.zeros(k, np.int64)
    S = np.zeros((k, d))
    Q = np.zeros((k, d))
    for a in range(A):
        for b in range(B):
            for c in range(C):
                v = lab[a, b, c]
                if v == invalid or v >= k:
                    continue
                cnt[v] += 1
                for f in range(d):
                    x = X[a, b, c, f]
                    S[v, f] += x
                    Q[v, f] += x * x
    return cnt, S, Q


_icm_colour_locked = _kernels._serialised(_icm_colour)  # one class (the dask engine's blocks)
_icm_classes_locked = _kernels._serialised(_icm_classes)
_icm_classes_rows_locked = _kernels._serialised(_icm_classes_rows)


def _icm_pass(X, lab, prot, inv, mu, inv2var, logsd, beta, is2d):
    """One ICM pass over the 8 (3D) / 4 (2D) parity classes, in the order (pa, pb, pc) with pc
    fastest — the pair (pa, pb, 0), (pa, pb, 1) row by row in one call; returns changes."""
    n = 0
    for pa in ((0,) if is2d else (0, 1)):
        for pb in (0, 1):
            n += int(_icm_classes_locked(X, lab, prot, inv, mu, inv2var, logsd, beta, pa, pb,
                                         np.array([0, 1]), 1 if is2d else 2))
    return n


def _model(X, lab, invalid, k, fixed_mu=None):
    """Means, 1/(2σ²) and Σ log σ per label from the current labels (empty labels keep the
    previous or given means with the largest variance seen)."""
    cnt, S, Q = _class_stats(X, lab, invalid, k)
    n = np.maximum(cnt, 1)[:, None]
    mu = S / n
    var = np.maximum(Q / n - mu ** 2, _VAR_FLOOR)
    empty = cnt == 0
    if empty.any():
        var[empty] = var[~empty].max(axis=0) if (~empty).any() else 1.0
        if fixed_mu is not None:
            mu[empty] = fixed_mu[empty]
    if fixed_mu is not None:
        mu = np.where(np.isfinite(fixed_mu), fixed_mu, mu)
    return mu, 0.5 / var, 0.5 * np.log(var).sum(axis=1), cnt


def potts_icm(features, labels, *, k: int, beta: float = 0.5, iterations: int = 3,
              invalid: int | None = None, protect=None, fixed_means=None, cancel=None,
              track_energy: bool = False):
    """Refine ``labels`` by ICM on a Potts model with Gaussian clusters (HMRF-EM).

    Parameters
    ----------
    features : float ndarray, the labels' shape plus a feature axis (d ≥ 1).
    labels : uint8 ndarray, 2D or 3D — labels 0..k−1 (``invalid`` = outside the region).
    k : int — number of labels.
    beta : float — Potts weight per disagreeing neighbour (in units of the data term, nats).
    iterations : int — ICM passes, each followed by re-estimating means and variances.
    invalid : int or None — label outside the region: never changed, never counted.
    protect : bool ndarray or None — voxels left alone (they still count as neighbours).
    fixed_means : (k, d) array or None — a mean per label that is not re-estimated (NaN = free).
    cancel : callable or None — checked after each pass.
    track_energy : bool — also compute the total energy before and after each pass (a serial
      pass over the volume each time; for tests and reports).

    Returns
    -------
    labels : ndarray (a new array of the input's shape and dtype)
    info : dict — ``energy`` (with ``track_energy``: the total energy before and after each
      pass, under that pass's model; else empty), ``changes`` (voxels changed per pass), ``means`` (k, d) of the final labels.
    """
    lab_in = np.asarray(labels)
    if lab_in.ndim not in (2, 3) or lab_in.dtype != np.uint8:
        raise SegmentationError(f"potts_icm: expected a 2D or 3D uint8 label array, got shape "
                                f"{lab_in.shape} dtype {lab_in.dtype}")
    feats = np.asarray(features, np.float32)
    if feats.shape[:-1] != lab_in.shape:
        raise SegmentationError(f"potts_icm: features shape {feats.shape} does not match labels "
                                f"shape {lab_in.shape} plus a feature axis")
    if not 2 <= k <= 254:
        raise SegmentationError(f"potts_icm: k={k} must be in 2..254")
    shape3 = (1,) * (3 - lab_in.ndim) + lab_in.shape
    lab = np.array(lab_in, np.uint8, order="C", copy=True).reshape(shape3)
    X = np.ascontiguousarray(feats).reshape(shape3 + feats.shape[-1:])
    inv = 255 if invalid is None else int(invalid)
    prot = (np.zeros((0, 0, 0), np.bool_) if protect is None
            else np.ascontiguousarray(protect, np.bool_).reshape(shape3))
    fixed = None if fixed_means is None else np.asarray(fixed_means, np.float64).reshape(k, -1)
    is2d = shape3[0] == 1
    energy, changes = [], []
    mu, inv2var, logsd, _ = _model(X, lab, inv, k, fixed)
    for _ in range(iterations):
        if track_energy:
            energy.append(float(_energy(X, lab, inv, mu, inv2var, logsd, float(beta))))
        n = _icm_pass(X, lab, prot, inv, mu, inv2var, logsd, float(beta), is2d)
        if track_energy:
            energy.append(float(_energy(X, lab, inv, mu, inv2var, logsd, float(beta))))
        changes.append(n)
        if cancel is not None and cancel():
            raise Cancelled("segmentation cancelled during the MRF refinement")
        mu, inv2var, logsd, _ = _model(X, lab, inv, k, fixed)
        if n == 0:
            break
    return lab.reshape(lab_in.shape), {"energy": energy, "changes": changes, "means": mu}
