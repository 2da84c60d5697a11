"""The grow's faster feature and model code gives the same numbers, bit for bit, as the plain
forms it replaced (scipy's two filters; the per-object loops of the model fit)."""

import numpy as np
import pytest
from scipy import ndimage as ndi

from tagcast.segmentation import grow_features as gf
from tagcast.segmentation import grow_models as gm


@pytest.mark.parametrize("shape,sig", [((30, 27, 25), (0.6, 0.6, 0.6)),
                                       ((1, 40, 33), (0.6, 0.6, 0.6)),
                                       ((20, 24, 26), (0.6, 0.3, 0.2)),
                                       ((90, 12, 14), (0.6, 0.6, 0.6))])
def test_smooth_and_gradient_equal_scipy(shape, sig):
    img = (np.random.default_rng(1).normal(size=shape) * 40 + 100).astype(np.float32)
    want = ndi.gaussian_filter(img, sig), ndi.gaussian_gradient_magnitude(img, sig)
    got = gf.smooth_and_gradient(img, sig)
    slabs = gf.slabwise(lambda a: gf.smooth_and_gradient(a, sig), img, sig[0],
                        check=lambda: None, n_out=2)
    for w, g, s in zip(want, got, slabs):
        assert g.dtype == np.float32
        assert np.array_equal(w, g) and np.array_equal(w, s)


def _folds_loop(coords, seed_label, n_folds):
    folds = np.zeros(seed_label.shape[0], np.int64)
    for lab in np.unique(seed_label):
        sel = np.flatnonzero(seed_label == lab)
        c = coords[:, sel]
        axis = int(np.argmax(c.max(axis=1) - c.min(axis=1)))
        order = np.argsort(c[axis], kind="stable")
        folds[sel[order]] = np.arange(sel.size) * n_folds // max(sel.size, 1)
    return folds


def test_seed_folds_equal_the_per_object_loop():
    rng = np.random.default_rng(2)
    coords = rng.integers(0, 6, size=(3, 400))      # many ties on every axis
    labels = rng.integers(0, 7, size=400)
    for n_folds in (2, 3, 5):
        assert np.array_equal(gm.seed_folds(coords, labels, n_folds),
                              _folds_loop(coords, labels, n_folds))
    assert gm.seed_folds(np.zeros((3, 0), int), np.zeros(0, int)).size == 0


def test_histograms_equal_add_at():
    rng = np.random.default_rng(3)
    bins = rng.integers(0, 256, size=(2, 300)).astype(np.uint8)
    labels = rng.integers(0, 5, size=300)
    centres = np.tile(np.arange(256) + 0.5, (2, 1))
    for weight, noise in ((None, 3.0), (rng.random(300), 3.0), (rng.random(300), 90.0)):
        for f in (0, 1):
            hist = np.zeros((5, 256))
            np.add.at(hist, (labels, bins[f]), 1.0 if weight is None else weight)
            kernel = max(gm._KERNEL_NOISE[f] * noise, 1.0)   # up to 90 bins: wider than a row
            want = ndi.gaussian_filter1d(hist, kernel, axis=1, mode="constant")
            got = gm._histograms(bins, labels, 5, centres, noise, weight, f)
            assert np.array_equal(want, got)


def test_pair_margin_equals_the_per_label_loop():
    rng = np.random.default_rng(4)
    bins = rng.integers(0, 256, size=(2, 500)).astype(np.uint8)
    labels = rng.integers(0, 6, size=500)
    centres = np.tile(np.arange(256) + 0.5, (2, 1))
    pair = rng.random((6, 6))
    got = gm.margin_tables(bins, labels, 6, centres, 2.0, free=[1], pair_weight=pair)
    objects = [0, 2, 3, 4, 5]
    for f, w in enumerate((gm.MODEL_WEIGHT, gm.TEXTURE_WEIGHT)):
        hist = gm._histograms(bins, labels, 6, centres, 2.0, None, f)
        hist /= np.maximum(hist.sum(axis=1, keepdims=True), 1e-12)
        nll = -np.log((1.0 - gm._FLOOR) * hist + gm._FLOOR / 256)
        for lab in range(6):
            diff = np.maximum(nll[lab] - nll[objects], 0.0)
            want = np.clip((pair[lab, objects, None] * diff).max(axis=0), 0.0, gm.MARGIN_CAP)
            if lab == 1:
                want[:] = 0.0
            assert np.array_equal(got[lab, f], (-w * want).astype(np.float32))


def test_sparse_row_smoothing_equals_scipy():
    from tagcast.segmentation import grow_kernels as gk
    rng = np.random.default_rng(5)
    for trial in range(60):
        rows, n_bins = int(rng.integers(1, 12)), int(rng.choice([7, 64, 256]))
        hist = np.zeros((rows, n_bins))
        for row in hist:
            filled = rng.integers(0, n_bins, size=int(rng.integers(0, 30)))
            np.add.at(row, filled, rng.random(filled.size) if trial % 2 else 1.0)
        sigma = float(rng.choice([1.0, 2.7, 21.0, 150.0]))
        assert np.array_equal(gk.smooth_sparse_rows(hist, gm._half_kernel(sigma)),
                              ndi.gaussian_filter1d(hist, sigma, axis=1, mode="constant"))


def _smooth_rows_merge(hist, weights):
    """The sparse smoothing as it was before its window moved with the bin: per bin, the
    window searched again and both sides merged by distance to the end (plain Python)."""
    n_rows, n_bins = hist.shape
    r = weights.shape[0] - 1
    out = np.zeros_like(hist)
    for row in range(n_rows):
        h = hist[row]
        nz = np.flatnonzero(h)
        m = nz.size
        for i in range(n_bins):
            lo = 0
            while lo < m and nz[lo] < i - r:
                lo += 1
            hi = lo
            while hi < m and nz[hi] <= i + r:
                hi += 1
            if lo == hi:
                continue
            acc = h[i] * weights[0]
            left, right = lo, hi - 1
            while True:
                dl = i - nz[left] if left < m and nz[left] < i else -1
                dr = nz[right] - i if right >= lo and nz[right] > i else -1
                if dl < 0 and dr < 0:
                    break
                if dl == dr:
                    acc += (h[i - dl] + h[i + dl]) * weights[dl]
                    left, right = left + 1, right - 1
                elif dl > dr:
                    acc += (h[i - dl] + 0.0) * weights[dl]
                    left += 1
                else:
                    acc += (0.0 + h[i + dr]) * weights[dr]
                    right -= 1
            out[row, i] = acc
    return out


def test_sparse_row_smoothing_equals_the_merge_it_replaced():
    from tagcast.segmentation import grow_kernels as gk
    rng = np.random.default_rng(8)
    for trial in range(40):
        rows, n_bins = int(rng.integers(1, 6)), int(rng.choice([1, 5, 64, 256]))
        hist = np.where(rng.random((rows, n_bins)) < rng.choice([0.02, 0.2, 0.9]),
                        rng.random((rows, n_bins)), 0.0)
        weights = gm._half_kernel(float(rng.choice([0.4, 1.0, 2.7, 21.0, 150.0])))
        got = gk.smooth_sparse_rows(hist, weights)
        assert np.array_equal(got.view(np.uint64), _smooth_rows_merge(hist, weights).view(np.uint64))


def test_fold_wins_equal_the_gathered_score_arrays():
    from tagcast.segmentation import grow_kernels as gk
    rng = np.random.default_rng(9)
    for trial in range(20):
        n_feat, n_labels, n_bins, n_test = 2, int(rng.integers(2, 9)), 256, int(rng.integers(1, 60))
        nll = -np.log(rng.random((n_feat, n_labels, n_bins)))
        nll[:, :, :40] = 3.0        # equal scores: the ties count a half
        bins = rng.integers(0, n_bins, size=(n_feat, n_test)).astype(np.uint8)
        lab = rng.integers(0, n_labels, size=n_test)
        weight, weights = rng.random(n_test), (1.0, 0.3)
        right, total = rng.random((n_labels, n_labels)), rng.random(n_labels)
        want_right, want_total = right.copy(), total.copy()
        score = np.zeros((n_labels, n_test))      # the form pair_reliability had
        for f in range(n_feat):
            score += weights[f] * nll[f][:, bins[f]]
        own = score[lab, np.arange(n_test)]
        wins = (own[None, :] < score) + 0.5 * (own[None, :] == score)
        np.add.at(want_right.T, lab, weight[:, None] * wins.T)
        np.add.at(want_total, lab, weight)
        gk.add_fold_wins(right, total, nll, np.asarray(weights), bins, lab.astype(np.int64), weight)
        assert np.array_equal(right, want_right) and np.array_equal(total, want_total)


def test_add_wins_equals_add_at():
    from tagcast.segmentation import grow_kernels as gk
    rng = np.random.default_rng(6)
    right, total = rng.random((7, 7)), rng.random(7)   # sums into earlier folds' values
    want_r, want_t = right.copy(), total.copy()
    lab = rng.integers(0, 7, size=300)
    weight = rng.random(300)
    wins = rng.integers(0, 3, size=(7, 300)) * 0.5
    np.add.at(want_r.T, lab, weight[:, None] * wins.T)
    np.add.at(want_t, lab, weight)
    gk.add_wins(right, total, lab.astype(np.int64), weight, wins)
    assert np.array_equal(right, want_r) and np.array_equal(total, want_t)


@pytest.mark.parametrize("n", [100, 8192, 20011, 107787, 600000])
def test_range_percentiles_equal_numpy(n):
    rng = np.random.default_rng(n)
    samples = [rng.normal(size=n), np.round(rng.normal(size=n) * 2), np.full(n, 3.5),
               np.sort(rng.exponential(size=n)), rng.standard_cauchy(size=n)]
    for a in samples:
        for dtype in (np.float32, np.float64):
            want = np.percentile(a.astype(dtype), [0.5, 99.5])
            got = gf.range_percentiles(a.astype(dtype))
            assert got.dtype == want.dtype and np.array_equal(got, want)


def test_quantise_equals_the_array_expression():
    rng = np.random.default_rng(10)
    feats = [(rng.normal(size=(13, 17, 19)) * 40 + 100).astype(np.float32),
             rng.exponential(size=(13, 17, 19)).astype(np.float32),
             np.full((13, 17, 19), 2.5, np.float32)]
    valid = rng.random(feats[0].size) < 0.7
    for mask in (None, valid):
        bins, centres = gf.quantise(feats, mask)
        for f, feat in enumerate(feats):   # the form quantise had, per feature
            flat = feat.ravel()
            lo, hi = np.percentile(flat if mask is None else flat[mask], [0.5, 99.5])
            width = (float(hi - lo) if hi > lo else 1.0) / gf.N_BINS
            idx = (flat - lo) / width
            np.clip(idx, 0, gf.N_BINS - 1, out=idx)
            assert np.array_equal(bins[f], idx.astype(np.uint8))
            assert np.array_equal(centres[f], lo + (np.arange(gf.N_BINS) + 0.5) * width)


def test_nonzero_seed_values_equal_unique():
    from tagcast.segmentation.grow import _nonzero_values
    rng = np.random.default_rng(7)
    for dtype, lo, hi in ((bool, 0, 2), (np.uint8, 0, 60), (np.int16, -3, 5), (np.int32, 0, 70000),
                          (np.uint64, 0, 9), (np.int64, 0, 1 << 40)):
        a = rng.integers(lo, hi, size=4000).astype(dtype)
        want = np.unique(a)
        assert [int(v) for v in _nonzero_values(a)] == [int(v) for v in want[want != 0]]


@pytest.mark.parametrize("shape", [(1, 1, 1), (1, 40, 33), (3, 1, 4), (9, 2, 11), (30, 27, 25),
                                   (12, 20, 70)])
def test_gauss_axis_equals_scipy(shape):
    from tagcast.segmentation._gauss1d import gauss_axis
    img = (np.random.default_rng(8).normal(size=shape) * 40 + 100).astype(np.float32)
    for sigma in (0.2, 0.6, 1.0, 3.0):    # radius 1-12: beyond the short axes' length
        for axis in (0, 1, 2):
            for order in (0, 1):
                want = ndi.gaussian_filter1d(img, sigma, axis, order, output=np.float32)
                got = gauss_axis(img, sigma, axis, order)
                assert got.dtype == np.float32 and np.array_equal(got, want)
    for sig in ((0.6, 0.6, 0.6), (1.0, 0.5, 0.25)):
        assert np.array_equal(gf.gaussian(img, sig), ndi.gaussian_filter(img, sig))
