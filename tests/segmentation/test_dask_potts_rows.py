"""The chunked Potts field reads a block with a halo of 4, 4, 8 voxels (was 8 on every axis, 9
with the tail protection), updates each class pair only on the rows that can reach the block's
core within a pass (3, 2, 1, 0 rows around it) and finds the tail protection's voxels once:
the labels stay the in-memory engine's voxel for voxel, and a reach or a halo one voxel short
gives other labels (the rules are tight, so the tests can fail)."""

from __future__ import annotations

import numpy as np
import pytest

da = pytest.importorskip("dask.array")
pytest.importorskip("zarr")

from tagcast.segmentation import SegmentParams, segment  # noqa: E402
from tagcast.segmentation.chunked import labels as chunked_labels  # noqa: E402
from tagcast.segmentation.chunked import segment_chunked  # noqa: E402


def _whole(store):
    return store.read(tuple(slice(0, n) for n in store.grid.shape))


@pytest.fixture(scope="module")
def case():
    """The bench's MR-like phantom at 64³ (its bright tail is protected), Potts field on."""
    from benchmarks.phantoms import make_phantom

    img, _ = make_phantom(64, setting="medium", supersample=1, seed=0)
    params = SegmentParams(spatial_prior="mrf")
    ref = segment(img, k=5, params=params)
    return img, params, ref


def _rows_counted(monkeypatch):
    """Rows the ICM kernel is asked to update, summed over the calls."""
    from tagcast.segmentation import mrf

    rows = []
    kernel = mrf._icm_classes_rows_locked

    def counted(X, lab, prot, inv, mu, iv, ls, beta, pa, pb, pcs, a0, a1, b0, b1):
        rows.append((min(a1, lab.shape[0]) - a0) * (min(b1, lab.shape[1]) - b0))
        return kernel(X, lab, prot, inv, mu, iv, ls, beta, pa, pb, pcs, a0, a1, b0, b1)

    monkeypatch.setattr(mrf, "_icm_classes_rows_locked", counted)
    return rows


@pytest.mark.parametrize("chunks", [24, 27])
def test_potts_rows_within_reach_give_memorys_labels(case, tmp_path, monkeypatch, chunks):
    img, params, ref = case
    rows = _rows_counted(monkeypatch)
    res = segment_chunked(da.from_array(img, chunks=chunks), k=5, params=params,
                          scratch=tmp_path)
    assert ref.report.tail_protected > 0 and sum(ref.report.vote_changes) > 100
    assert res.report.tail_protected == ref.report.tail_protected
    assert res.report.vote_changes == ref.report.vote_changes
    np.testing.assert_array_equal(_whole(res.labels), ref.labels)
    # the rows asked for: each pair's reach around every block's core (clipped to the volume),
    # against the 8-deep padded blocks every pair swept before
    passes, n_c = len(res.report.vote_changes), len(_regions(chunks))

    def rows_along(r):
        return sum(min(s.stop + r, 64) - max(s.start - r, 0) for s in _regions(chunks))

    expected = passes * n_c * sum(rows_along(r) ** 2 for r in chunked_labels.PAIR_REACH)
    assert sum(rows) == expected
    assert expected < 0.8 * passes * n_c * 4 * rows_along(8) ** 2
    assert not any(p.name == "protected.zarr" for p in tmp_path.iterdir())  # scratch cleaned


def _regions(chunks):
    return [slice(i, min(i + chunks, 64)) for i in range(0, 64, chunks)]


def _random_block(seed, n=40, k=4):
    """Random labels and features, a model that weighs the neighbours heavily: most voxels
    change in a pass, so changes chain through all 8 classes."""
    rng = np.random.default_rng(seed)
    X = rng.normal(0, 1, (n, n, n, 1)).astype(np.float32)
    lab = rng.integers(0, k, (n, n, n)).astype(np.uint8)
    mu = np.linspace(-1, 1, k)[:, None]
    inv2var = np.full((k, 1), 0.5)
    logsd = np.zeros(k)
    return X, lab, (mu, inv2var, logsd)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("lo", [(0, 0, 0), (1, 0, 1), (1, 1, 0)])
def test_the_row_reach_is_what_the_core_needs_and_no_less(seed, lo, monkeypatch):
    """One pass on a padded block (8 around a 24³ core): the rows within reach give the core
    that the whole padded block's pass gives (mrf._icm_classes on every row, as before);
    a pair's reach one row shorter gives another core — the reach is tight."""
    from tagcast.segmentation import mrf

    X, lab0, model = _random_block(seed)
    inner = (slice(8, 32),) * 3
    mu, inv2var, logsd = model
    none = np.zeros((0, 0, 0), np.bool_)

    def whole():
        lab = lab0.copy()
        pcs = np.array([lo[2] % 2, (1 + lo[2]) % 2])
        for pa in (0, 1):
            for pb in (0, 1):
                mrf._icm_classes(X, lab, none, 255, mu, inv2var, logsd, 2.0,
                                 (pa - lo[0]) % 2, (pb - lo[1]) % 2, pcs, 2)
        return lab[inner]

    def rows():
        lab = lab0.copy()
        chunked_labels.icm_pass_rows(X, lab, none, model, 2.0, list(lo), inner)
        return lab[inner]

    ref = whole()
    assert np.count_nonzero(ref != lab0[inner]) > ref.size // 10   # a pass that moves a lot
    np.testing.assert_array_equal(rows(), ref)
    for m in range(4):
        short = list(chunked_labels.PAIR_REACH)
        if short[m] == 0:
            continue
        short[m] -= 1
        monkeypatch.setattr(chunked_labels, "PAIR_REACH", tuple(short))
        assert np.count_nonzero(rows() != ref) > 0, short
        monkeypatch.undo()


@pytest.mark.parametrize("seed", [0, 1])
def test_the_halo_is_what_the_core_needs_on_axes_0_and_1(seed):
    """The pass on the block grown by POTTS_DEPTH (4, 4, 8) gives the core the 8-deep block's
    pass gives; 3 on axis 0 or 1 gives another core."""
    X, lab0, model = _random_block(seed)
    cores = {}
    for halo in (chunked_labels.POTTS_DEPTH, (8, 8, 8), (3, 4, 8), (4, 3, 8)):
        box = tuple(slice(8 - h, 32 + h) for h in halo)
        lab = np.ascontiguousarray(lab0[box])
        inner = tuple(slice(h, h + 24) for h in halo)
        chunked_labels.icm_pass_rows(np.ascontiguousarray(X[box]), lab,
                                     np.zeros((0, 0, 0), np.bool_), model, 2.0,
                                     [8 - h for h in halo], inner)
        cores[halo] = lab[inner]
    assert chunked_labels.POTTS_DEPTH == (4, 4, 8)
    np.testing.assert_array_equal(cores[(4, 4, 8)], cores[(8, 8, 8)])
    assert np.count_nonzero(cores[(3, 4, 8)] != cores[(8, 8, 8)]) > 0
    assert np.count_nonzero(cores[(4, 3, 8)] != cores[(8, 8, 8)]) > 0
