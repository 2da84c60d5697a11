"""The Potts field's colour-class update (segmentation.mrf._icm_colour) gives exactly the labels
of its previous voxel-by-voxel version, kept here as the oracle: on crops of the shared real CT
and MR (TotalSegmentator examples), with invalid and protected voxels, with more labels than the
row update takes (k = 20: the voxel-by-voxel path), in 2D, and through the whole default
pipeline on the MR crop."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from tagcast.segmentation import mrf, segment


@njit(cache=True)
def _oracle_colour(X, lab, protect, invalid, mu, inv2var, logsd, beta, pa, pb, pc, step_a):
    """mrf._icm_colour as it was before the row update (serial: a colour class has no
    neighbours inside it, so the order within it does not matter)."""
    A, B, C = lab.shape
    k, d = mu.shape
    use_protect = protect.shape[0] == A
    changed = 0
    counts = np.zeros(k, np.int32)
    for a in range(pa, A, step_a):
        for b in range(pb, B, 2):
            for c in range(pc, C, 2):
                v = lab[a, b, c]
                if v == invalid or (use_protect and protect[a, b, c]):
                    continue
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
                best = v
                best_e = 1e300
                for j in range(k):
                    e = logsd[j] + beta * (n_nb - counts[j])
                    for f in range(d):
                        r = X[a, b, c, f] - mu[j, f]
                        e += r * r * inv2var[j, f]
                    if j == v:
                        e -= 1e-9
                    if e < best_e:
                        best_e = e
                        best = j
                if best != v:
                    lab[a, b, c] = best
                    changed += 1
    return changed


def _scaled(img):
    lo, hi = np.percentile(img, [0.5, 99.5])
    return np.clip((img - lo) / (hi - lo) * 2 - 1, -1, 1).astype(np.float32)


def _start(x, k):
    """Nearest of k evenly spaced centres: a noisy start the field has much to change in."""
    centres = np.linspace(-0.9, 0.9, k, dtype=np.float32)
    return np.argmin(np.abs(x[..., None] - centres), axis=-1).astype(np.uint8)


def _crop(path, box):
    nib = pytest.importorskip("nibabel")
    return np.asarray(nib.load(path).dataobj)[box].astype(np.float32)


CROPS = [("example_mr_sm.nii.gz", (slice(10, 106), slice(0, 91), slice(0, 20))),
         ("example_ct.nii.gz", (slice(13, 109), slice(5, 101), slice(8, 72)))]


def _oracle_pass(X, lab, prot, inv, mu, inv2var, logsd, beta, is2d):
    """One pass as before: the 8 (4) parity classes one after the other, pc fastest."""
    n = 0
    for pa in ((0,) if is2d else (0, 1)):
        for pb in (0, 1):
            for pc in (0, 1):
                n += _oracle_colour(X, lab, prot, inv, mu, inv2var, logsd, beta, pa, pb, pc,
                                    1 if is2d else 2)
    return n


def _both(monkeypatch, x, start, **kw):
    new, info_new = mrf.potts_icm(x[..., None], start, **kw)
    with monkeypatch.context() as m:
        m.setattr(mrf, "_icm_pass", _oracle_pass)
        old, info_old = mrf.potts_icm(x[..., None], start, **kw)
    return new, old, info_new["changes"], info_old["changes"]


@pytest.mark.parametrize("name, box", CROPS)
@pytest.mark.parametrize("k", [5, 20])
def test_real_crops_give_the_previous_labels(totalseg_dir, monkeypatch, name, box, k):
    x = _scaled(_crop(totalseg_dir / name, box))
    start = _start(x, k)
    new, old, ch_new, ch_old = _both(monkeypatch, x, start, k=k, beta=0.6, iterations=4)
    assert ch_old[0] > 1000  # the field really moves labels here
    assert ch_new == ch_old
    np.testing.assert_array_equal(new, old)


@pytest.mark.parametrize("k", [5, 20])
def test_one_class_update_as_the_dask_engine_calls_it(totalseg_dir, k):
    # segmentation/chunked calls mrf._icm_colour_locked one parity class at a time
    x = _scaled(_crop(totalseg_dir / CROPS[1][0], CROPS[1][1]))
    lab = _start(x, k)
    X = x[..., None]
    mu, inv2var, logsd, _ = mrf._model(X, lab, 255, k)
    prot = np.zeros((0, 0, 0), np.bool_)
    ref = lab.copy()
    for pa, pb, pc in [(0, 0, 0), (1, 0, 1), (0, 1, 1), (1, 1, 0)]:
        n_new = mrf._icm_colour_locked(X, lab, prot, 255, mu, inv2var, logsd, 0.6, pa, pb, pc, 2)
        n_old = _oracle_colour(X, ref, prot, 255, mu, inv2var, logsd, 0.6, pa, pb, pc, 2)
        assert n_new == n_old > 100
        np.testing.assert_array_equal(lab, ref)


def test_invalid_and_protected_voxels_give_the_previous_labels(totalseg_dir, monkeypatch):
    name, box = CROPS[0]
    x = _scaled(_crop(totalseg_dir / name, box))
    start = _start(x, 5)
    rng = np.random.default_rng(3)
    start[x < -0.8] = 7  # an invalid label below k's packed limit
    protect = rng.random(x.shape) < 0.1
    new, old, ch_new, ch_old = _both(monkeypatch, x, start, k=5, beta=0.8, iterations=3,
                                     invalid=7, protect=protect)
    assert ch_old[0] > 1000 and ch_new == ch_old
    np.testing.assert_array_equal(new, old)
    assert (new[start == 7] == 7).all() and (new[protect] == start[protect]).all()


def test_2d_slice_gives_the_previous_labels(totalseg_dir, monkeypatch):
    name, box = CROPS[1]
    x = _scaled(_crop(totalseg_dir / name, box)[:, :, 30])
    start = _start(x, 5)
    new, old, ch_new, ch_old = _both(monkeypatch, x, start, k=5, beta=0.6, iterations=4)
    assert ch_old[0] > 50 and ch_new == ch_old
    np.testing.assert_array_equal(new, old)


def test_default_pipeline_on_the_mr_crop_gives_the_previous_labels(totalseg_dir, monkeypatch):
    img = _crop(totalseg_dir / CROPS[0][0], CROPS[0][1])
    res = segment(img, k=5, spacing=(3.0, 3.0, 3.0))
    assert res.report.modality == "mr" and res.params.spatial_prior == "mrf"
    monkeypatch.setattr(mrf, "_icm_pass", _oracle_pass)
    ref = segment(img, k=5, spacing=(3.0, 3.0, 3.0))
    np.testing.assert_array_equal(res.labels, ref.labels)


def test_the_energy_counts_each_differing_valid_neighbour_pair_once():
    """mrf._energy against a brute-force sum (data terms + β per unordered pair of valid,
    differently labelled 26-neighbours; invalid and out-of-range labels count for nothing)."""
    from tagcast.segmentation import mrf

    rng = np.random.default_rng(0)
    A, B, C, k, d = 7, 6, 5, 4, 2
    lab = rng.integers(0, k + 1, (A, B, C)).astype(np.int32)     # k: the invalid label
    X, mu = rng.normal(size=(A, B, C, d)), rng.normal(size=(k, d))
    inv2var, logsd = np.abs(rng.normal(size=(k, d))), rng.normal(size=k)
    data, pairs = 0.0, 0
    for a, b, c in np.ndindex(A, B, C):
        v = lab[a, b, c]
        if v >= k:
            continue
        data += logsd[v] + ((X[a, b, c] - mu[v]) ** 2 * inv2var[v]).sum()
        for da, db, dc in np.ndindex(3, 3, 3):
            aa, bb, cc = a + da - 1, b + db - 1, c + dc - 1
            if (da, db, dc) != (1, 1, 1) and 0 <= aa < A and 0 <= bb < B and 0 <= cc < C:
                u = lab[aa, bb, cc]
                pairs += bool(u < k and u != v)
    got = mrf._energy(X, lab, k, mu, inv2var, logsd, 0.7)
    assert np.isclose(got, data + 0.7 * pairs / 2.0)
