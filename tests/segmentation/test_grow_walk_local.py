"""The ``"adaptive-walk"`` band walk re-solves only the labels whose systems changed, with the
result of a full walk; it honours ``cancel`` and reports progress (segmentation/grow_walk.py,
grow_walk_plan.py, grow_walk_kernels.py, session 11); the three ``adaptive`` bodies share one
delegating base (grow_delegate.py)."""

import numpy as np
import pytest
from numba import njit
from tagcast.segmentation import SeedGrower
from tagcast.segmentation import grow_walk as gw
from tagcast.segmentation import grow_walk_kernels as gwk
from tagcast.segmentation.errors import Cancelled
from tagcast.segmentation.grow_delegate import DelegatingGrow
from tagcast.segmentation.grow_lone import LoneGrow
from tagcast.segmentation.grow_selftrain import SelfTrainGrow
from tests.segmentation.test_grow_walk import BG, _scene, _voronoi


@njit
def _apply_session10(nb, wt, deg, x, out):
    for u in range(x.size):
        acc = deg[u] * x[u]
        for d in range(6):
            v = nb[u, d]
            if v >= 0:
                acc -= wt[u, d] * x[v]
        out[u] = acc


@njit
def _pcg_session10(nb, wt, deg, rhs, x, tol, maxiter):
    """Session 10's ``grow_walk._pcg``, as it was (the fused kernel must equal it)."""
    n = x.size
    bnorm = np.sqrt(np.sum(rhs * rhs))
    if bnorm == 0.0:
        x[:] = 0.0
        return 0
    ax = np.empty(n)
    _apply_session10(nb, wt, deg, x, ax)
    r = rhs - ax
    z = r / deg
    p = z.copy()
    rz = np.sum(r * z)
    for it in range(maxiter):
        if np.sqrt(np.sum(r * r)) <= tol * bnorm:
            return it
        _apply_session10(nb, wt, deg, p, ax)
        alpha = rz / np.sum(p * ax)
        x += alpha * p
        r -= alpha * ax
        z = r / deg
        rz_new = np.sum(r * z)
        p = z + (rz_new / rz) * p
        rz = rz_new
    return maxiter


@pytest.mark.parametrize("seed,steps", [(0, 1), (1, 7), (2, 10_000)])
def test_the_solver_in_steps_is_session_10s_pcg_bit_for_bit(seed, steps):
    labels, fixed, intensity = _voronoi(seed)
    inside = gw.boundary_band(labels, 2) & ~fixed
    shape = np.asarray(labels.shape, np.int64)
    unknown, nb, wt, deg, rhs, x = gwk.walk_system(
        shape, inside.ravel(), labels.ravel(), intensity.ravel(), 1, 1.0, np.zeros(3, np.int64),
        shape)
    assert np.array_equal(unknown, np.flatnonzero(inside))
    assert x[-1] == 0 and x.size == deg.size + 1 and (nb[wt == 0] == deg.size).all()
    nb_old = np.where(nb == deg.size, -1, nb).astype(np.int64)   # session 10's "no neighbour"
    want = x[:-1].copy()
    its = _pcg_session10(nb_old, wt, deg, rhs, want, 1e-3, 300)
    got, work, state = x.copy(), np.zeros((4, x.size)), np.zeros(gwk.STATE)
    calls = 1
    while not gwk.pcg_steps(nb, wt, deg, rhs, got, work, state, 1e-3, 300, steps):
        calls += 1
    assert its > 3 and state[3] == its and calls == max(1, -(-its // steps))
    assert got[-1] == 0 and np.array_equal(got[:-1], want)


def _blobs_labels(seed=7):
    """Eight separate balls (labels 1..8) in a background (0), a few voxels unlabelled, a
    few fixed: the labels' boxes apart but for the background's."""
    rng = np.random.default_rng(seed)
    grid = np.stack(np.meshgrid(*[np.arange(s) for s in (16, 60, 60)], indexing="ij"), -1)
    labels = np.zeros(grid.shape[:3], np.int32)
    for k, c in enumerate([(8, y, x) for y in (10, 30, 50) for x in (10, 30, 50)][:8]):
        labels[((grid - c) ** 2).sum(-1) <= 16 + rng.integers(0, 10)] = k + 1
    intensity = (rng.normal(0, 1, labels.shape) + 2.0 * (labels > 0)).astype(np.float32)
    labels[rng.random(labels.shape) < 0.002] = -1
    fixed = rng.random(labels.shape) < 0.03
    return labels, fixed, intensity


def _changes(labels, fixed, rng):
    """A flood's change after a stroke: a few voxels at one ball's rim given to the ball, a
    fixed voxel more."""
    lab, fix = labels.copy(), fixed.copy()
    ball = int(rng.integers(1, 9))
    z, y, x = np.argwhere(labels == ball).max(0)
    lab[z - 1:z + 1, y - 1:y + 2, x:x + 2] = ball
    fix[z, y, x] = True
    return lab, fix


def test_a_rewalk_with_the_memo_equals_a_walk_without_it_and_solves_less():
    labels, fixed, intensity = _blobs_labels()
    memo = gw.WalkMemo()
    first = gw.refine_band(labels, fixed, intensity, width=2, scale=1.0, memo=memo)
    assert np.array_equal(first, gw.refine_band(labels, fixed, intensity, width=2, scale=1.0))
    assert memo.systems == 9 and np.count_nonzero(first != labels) > 0
    rng = np.random.default_rng(3)
    for _ in range(4):
        labels, fixed = _changes(labels, fixed, rng)
        got = gw.refine_band(labels, fixed, intensity, width=2, scale=1.0, memo=memo)
        want = gw.refine_band(labels, fixed, intensity, width=2, scale=1.0)
        assert np.array_equal(got, want)
        assert memo.systems == 2                          # the ball and the background
    gw.refine_band(labels, fixed, intensity, width=2, scale=1.0, memo=memo)
    assert memo.systems == 0                              # nothing changed: nothing solved


def test_a_label_that_vanishes_or_appears_is_rewalked_exactly():
    labels, fixed, intensity = _blobs_labels(seed=8)
    memo = gw.WalkMemo()
    gw.refine_band(labels, fixed, intensity, width=2, scale=1.0, memo=memo)
    gone = labels.copy()
    gone[gone == 3] = 0                                   # ball 3 flooded over
    for lab in (gone, labels):                            # ... and back
        got = gw.refine_band(lab, fixed, intensity, width=2, scale=1.0, memo=memo)
        assert np.array_equal(got, gw.refine_band(lab, fixed, intensity, width=2, scale=1.0))


def test_other_constants_or_another_intensity_start_afresh():
    labels, fixed, intensity = _blobs_labels(seed=9)
    memo = gw.WalkMemo()
    gw.refine_band(labels, fixed, intensity, width=2, scale=1.0, memo=memo)
    got = gw.refine_band(labels, fixed, intensity, width=1, scale=1.0, memo=memo)
    assert np.array_equal(got, gw.refine_band(labels, fixed, intensity, width=1, scale=1.0))
    other = intensity * 1.5
    got = gw.refine_band(labels, fixed, other, width=1, scale=1.0, memo=memo)
    assert np.array_equal(got, gw.refine_band(labels, fixed, other, width=1, scale=1.0))
    assert memo.systems == 9                             # solved again from the start


def test_a_cancel_at_the_second_label_stops_the_walk_and_keeps_the_memo():
    labels, fixed, intensity = _blobs_labels()
    memo = gw.WalkMemo()
    reported, asked = [], []

    def cancel():                                         # fires once the first label is done
        asked.append(len(reported))
        return len(reported) >= 1

    with pytest.raises(Cancelled):
        gw.refine_band(labels, fixed, intensity, width=2, scale=1.0, memo=memo,
                       cancel=cancel, progress=reported.append)
    assert len(reported) == 1 and asked[-1] == 1          # stopped at the second label
    assert asked.count(0) >= 2                            # asked before and inside the first
    assert memo.labels is None                            # a cancelled walk leaves no memo
    got = gw.refine_band(labels, fixed, intensity, width=2, scale=1.0, memo=memo)
    assert np.array_equal(got, gw.refine_band(labels, fixed, intensity, width=2, scale=1.0))


def test_the_grow_cancels_in_the_walk_and_grows_exactly_afterwards():
    img, seeds = _scene()
    grower = SeedGrower(img, method="adaptive-walk")
    seen = []

    def cancel():                                         # once the flood's share is done
        return bool(seen) and seen[-1] > 1.0 - gw.WALK_SHARE

    with pytest.raises(Cancelled):
        grower.grow(seeds, background=BG, progress=seen.append, cancel=cancel)
    assert seen[-1] < 1.0
    fresh = SeedGrower(img, method="adaptive-walk").grow(seeds, background=BG)
    assert np.array_equal(grower.grow(seeds, background=BG), fresh)


def test_the_grow_reports_the_walk_monotone_up_to_one():
    img, seeds = _scene()
    seen = []
    SeedGrower(img, method="adaptive-walk").grow(seeds, background=BG, progress=seen.append)
    assert seen[-1] == 1.0 and all(b >= a for a, b in zip(seen, seen[1:]))
    walk = [f for f in seen if f > 1.0 - gw.WALK_SHARE]
    assert len(walk) >= 3                                 # the walk's labels report too


def _blobs(seed=2):
    """Six separate spheres of different brightness in a dim body (the background's band is
    one component per sphere), seeds at their centres and background dots."""
    rng = np.random.default_rng(seed)
    grid = np.stack(np.meshgrid(*[np.arange(s) for s in (20, 50, 34)], indexing="ij"), -1)
    img = 20.0 + rng.normal(0, 4.0, grid.shape[:3])
    seeds = np.zeros(img.shape, np.int16)
    for k, c in enumerate([(10, y, x) for y in (8, 25, 42) for x in (8, 25)]):
        ball = ((grid - c) ** 2).sum(-1) <= 25
        img[ball] += 25.0 + 6.0 * k
        seeds[c[0] - 1:c[0] + 2, c[1] - 1:c[1] + 2, c[2]] = k + 1
    seeds[::6, ::6, -1] = BG
    return img.astype(np.float32), seeds


def _walked_without_memo(body, seeds):
    """The grower's last flood walked from scratch (no memo), composed as the grow does."""
    base, run = body.base, body.base._last
    fixed = (run["state"] != gw.FREE).reshape(base._grid)
    label = gw.refine_band(run["label"].reshape(base._grid), fixed,
                           base._ir[:, 0].reshape(base._grid), width=gw.WIDTH, scale=gw.SCALE)
    return base._compose(run, label.ravel(), seeds, None, BG)


def test_strokes_and_erasing_regrow_as_fresh_growers_with_less_solved():
    img, seeds = _blobs()
    grower = SeedGrower(img, method="adaptive-walk")
    grower.grow(seeds, background=BG)
    body = grower._body
    assert body.memo.systems == 7                         # six spheres and the background
    more = seeds.copy()
    more[10, 9:11, 7:9] = 1                               # a small stroke inside sphere 1
    erased = more.copy()
    erased[erased == 6] = 0
    erased[9:12, 41, 25] = 6                              # sphere 6's seeds painted anew
    for step, incremental in ((more, True), (erased, False)):
        got = grower.grow(step, background=BG)
        assert grower.last_was_incremental == incremental
        if not incremental:                               # a full flood: what a fresh grower gives
            assert np.array_equal(got, SeedGrower(img, method="adaptive-walk").grow(
                step, background=BG))
        assert np.array_equal(got, _walked_without_memo(body, step))
        if incremental:
            assert body.memo.systems < 7                  # not every label solved again
    grower.reset_front()                                  # the exact re-grow: a full flood
    assert np.array_equal(grower.grow(more, background=BG),
                          SeedGrower(img, method="adaptive-walk").grow(more, background=BG))


def test_the_three_adaptive_bodies_delegate_through_one_base():
    img, seeds = _scene()
    for method, cls in (("adaptive-walk", gw.WalkGrow), ("adaptive-lone", LoneGrow),
                        ("adaptive-selftrain", SelfTrainGrow)):
        assert issubclass(cls, DelegatingGrow)
        grower = SeedGrower(img, method=method)
        assert type(grower._body) is cls and grower._body.base.method == "adaptive"
        grower.grow(seeds, background=BG)
        more = seeds.copy()
        more[10, 10, 10] = 1
        grower.grow(more, background=BG)
        assert grower.last_was_incremental == grower._body.base.last_was_incremental
        grower.reset_front()
        assert grower._body.base._last is None


def test_the_separable_dilation_is_scipys_cube_dilation():
    from scipy import ndimage as ndi
    from tagcast.segmentation.grow_walk_plan import dilated
    rng = np.random.default_rng(0)
    for _ in range(60):
        mask = rng.random(tuple(rng.integers(1, 12, 3))) < 0.05
        for by in (1, 2, 4):
            want = ndi.binary_dilation(mask, np.ones((3, 3, 3), bool), iterations=by)
            got = dilated(mask, by)
            assert got.dtype == bool and np.array_equal(got, want)


def test_an_unknown_with_no_conducting_neighbour_does_not_stop_the_walk():
    """A band voxel whose six neighbours are all unlabelled has degree 0: its system divides by
    zero, which gives nan as session 10's array operations did (a scene reopened on the CT grew
    into ZeroDivisionError before error_model="numpy")."""
    labels, fixed, intensity = _blobs_labels()
    fixed[:] = False
    z, y, x = 8, 10, 10 + 5                               # beside ball 1
    labels[z - 1:z + 2, y - 1:y + 2, x - 1:x + 2] = -1
    labels[z, y, x] = 1                                   # isolated by unlabelled faces
    got = gw.refine_band(labels, fixed, intensity, width=2, scale=1.0)
    assert ((got >= 0) == (labels >= 0)).all() and got[z, y, x] >= 0


def test_a_barred_voxel_never_takes_its_barred_label_and_none_barred_changes_nothing():
    """BARRIER's per-object barrier in the walk: a voxel barred for label v is left out of v's
    system (its probability for v is 0), so the walk never gives it v; no voxel barred (all -1,
    or None) is the walk as before, voxel for voxel."""
    labels, fixed, intensity = _blobs_labels(seed=11)
    plain = gw.refine_band(labels, fixed, intensity, width=2, scale=1.0)
    none = np.full(labels.shape, -1, np.int32)
    assert np.array_equal(plain, gw.refine_band(labels, fixed, intensity, width=2, scale=1.0,
                                                barred=none))
    took = (plain != labels) & (plain > 0)             # voxels the walk gave to a ball
    assert np.count_nonzero(took) > 10
    barred = none.copy()
    barred[took] = plain[took]                         # ... now barred for exactly that ball
    got = gw.refine_band(labels, fixed, intensity, width=2, scale=1.0, barred=barred)
    assert not np.any(got[took] == plain[took])
    untouched = ~gw.boundary_band(labels, 2) | fixed
    assert np.array_equal(got[untouched], labels[untouched])


def test_a_rewalk_after_the_barrier_changes_equals_a_walk_without_memo():
    labels, fixed, intensity = _blobs_labels(seed=12)
    memo = gw.WalkMemo()
    plain = gw.refine_band(labels, fixed, intensity, width=2, scale=1.0, memo=memo)
    barred = np.full(labels.shape, -1, np.int32)
    took = np.argwhere((plain != labels) & (plain > 0))
    for k, (z, y, x) in enumerate(took[:3]):           # bar one voxel more each time, then none
        barred[z, y, x] = plain[z, y, x]
        got = gw.refine_band(labels, fixed, intensity, width=2, scale=1.0, memo=memo,
                             barred=barred)
        assert np.array_equal(got, gw.refine_band(labels, fixed, intensity, width=2, scale=1.0,
                                                  barred=barred))
        assert 1 <= memo.systems < 9                   # only the labels the change reaches
    got = gw.refine_band(labels, fixed, intensity, width=2, scale=1.0, memo=memo)
    assert np.array_equal(got, plain)


@njit
def _walk_system_session11(shape, inside, lab, inten, value, inv_scale2, origin, full):
    """Session 11's ``walk_system`` as it was (every edge weighed from both of its sides)."""
    n = inside.size
    pos = np.full(n, -1, np.int64)
    k = 0
    for i in range(n):
        if inside[i]:
            pos[i] = k
            k += 1
    nb = np.full((k, 6), k, np.int32)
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
                continue
            diff = inten[i] - inten[j]
            w = np.exp(-diff * diff * inv_scale2) + 1e-6
            deg[u] += w
            if pos[j] >= 0:
                nb[u, d] = pos[j]
                wt[u, d] = w
            elif lab[j] == value:
                rhs[u] += w
    return unknown, nb, wt, deg, rhs, start


@pytest.mark.parametrize("seed", [0, 1])
def test_the_system_weighing_each_edge_once_is_session_11s_bit_for_bit(seed):
    """An edge between two unknowns is weighed once (session 12): every array of every label's
    system equals session 11's, bit for bit (float32 and float64 intensity)."""
    labels, fixed, intensity = _voronoi(seed)
    labels[np.random.default_rng(seed + 5).random(labels.shape) < 0.03] = -1   # do not conduct
    band = gw.boundary_band(labels, 2) & ~fixed & (labels >= 0)
    shape = np.asarray(labels.shape, np.int64)
    for inten in (intensity.astype(np.float32), intensity.astype(np.float64) * 1.37):
        for value in np.unique(labels[labels >= 0])[:4]:
            args = (shape, band.ravel(), labels.ravel().astype(np.int32), inten.ravel(),
                    int(value), 1.0 / 0.7 ** 2, np.zeros(3, np.int64), shape)
            want, got = _walk_system_session11(*args), gwk.walk_system(*args)
            assert got[0].size > 10
            for a, b in zip(want, got):
                assert a.dtype == b.dtype and np.array_equal(a.view(np.uint8), b.view(np.uint8))
