"""``"adaptive-selftrain"``: the adaptive grow run a second time with each pair's weight bounded
by how well the pair's models tell the first grow's region interiors apart
(segmentation/grow_selftrain.py; docs/grow.md "Pair weights learnt from a first pass")."""

from __future__ import annotations

import numpy as np
from tagcast.segmentation import grow_selftrain as st
from tagcast.segmentation.grow import SeedGrower, grow_from_seeds


def _ramp_scene():
    """Two objects on one intensity ramp, split by a dark line; each seeded at its far end, so
    the seeds separate perfectly while the regions' inner parts look like neither."""
    rng = np.random.default_rng(2)
    img = np.tile(np.linspace(0, 100, 64), (6, 40, 1)) + rng.normal(0, 2, (6, 40, 64))
    img[:, :, 31:33] -= 40
    seeds = np.zeros(img.shape, np.int16)
    seeds[2:4, 18:21, 2:5] = 1
    seeds[2:4, 18:21, 59:62] = 2
    return img.astype(np.float32), seeds


def test_interior_is_the_voxels_whose_six_neighbours_share_their_label():
    lab = np.zeros((1, 4, 5), np.int32)
    lab[0, :, 3:] = 1
    lab[0, 0, 0] = -1
    inner = st.interior(lab)
    # brute force: every in-volume face neighbour has the same label, and the label is set
    want = np.zeros_like(inner)
    for idx in np.ndindex(lab.shape):
        if lab[idx] < 0:
            continue
        ok = True
        for ax in range(3):
            for d in (-1, 1):
                n = list(idx)
                n[ax] += d
                if 0 <= n[ax] < lab.shape[ax] and lab[tuple(n)] != lab[idx]:
                    ok = False
        want[idx] = ok
    assert np.array_equal(inner, want)
    assert int(inner.sum()) == 9      # column 0 rows 2-3, column 1 rows 1-3, column 4 all


def test_region_samples_leave_out_seeds_and_the_background_and_keep_every_nth():
    label = np.zeros((1, 10, 10), np.int32)
    label[0, :, 5:] = 1
    label[0, :, :2] = 2          # the background's label here
    flat = label.ravel()
    seed_index = np.array([np.ravel_multi_index((0, 5, 7), label.shape)])
    idx, lab = st.region_samples(flat, label.shape, seed_index, free=[2], n_labels=3,
                                 per_object=1000)
    inner = st.interior(label).ravel()
    assert set(np.unique(lab)) == {0, 1}
    assert seed_index[0] not in idx
    assert np.array_equal(np.sort(idx), np.flatnonzero(inner & (flat != 2)
                                                       & (np.arange(flat.size) != seed_index[0])))
    few, few_lab = st.region_samples(flat, label.shape, seed_index, free=[2], n_labels=3,
                                     per_object=5)
    # label 1's 29 interior voxels (30 less the seed) every 29 // 5 = 5th: 6 of them
    assert int(np.sum(few_lab == 1)) == 6 and set(few) <= set(idx)


def test_region_reliability_is_the_rescaled_balanced_accuracy_of_each_pair():
    nll = np.array([[[0.0, 5.0, 1.0], [5.0, 0.0, 1.0], [1.0, 1.0, 1.0]]])   # (F, K, B)
    bins = np.array([[0, 0, 0, 0, 1, 1, 2, 2]])
    sample_index = np.arange(8)
    # label 0: bins 0, 0, 0, 0 (all right against 1); label 1: bins 1, 1, 2, 2 (2 right, 2 ties)
    sample_label = np.array([0, 0, 0, 0, 1, 1, 1, 1])
    rel = st.region_reliability(nll, bins, sample_index, sample_label, 3, free=[2], weights=(1.0,),
                                full=0.7)
    pair = 0.5 * (1.0 + 0.75)                    # balanced accuracy of the 0-1 choice
    assert rel[0, 1] == rel[1, 0] == min(1.0, (2 * pair - 1) / 0.7)
    assert rel[0, 2] == rel[2, 1] == 1.0         # the background's pairs
    same = st.region_reliability(nll, bins, sample_index, np.array([0, 0, 0, 0, 1, 1, 1, 1]), 3,
                                 free=[2], weights=(1.0,), full=0.25)
    assert same[0, 1] == 1.0                     # at or past `full`: fully trusted


def test_bounds_lower_only_the_pairs_the_regions_show_clearly_less_trustworthy():
    pair = np.array([[0.0, 0.9, 0.5], [0.9, 0.0, 1.0], [0.5, 1.0, 0.0]])
    limit = np.array([[0.0, 0.4, 0.4], [0.4, 0.0, 0.95], [0.4, 0.95, 0.0]])
    out = st.bounds(limit, pair)
    assert out[0, 1] == out[1, 0] == 0.4          # 0.5 below the seeds' 0.9: lowered
    assert out[0, 2] == 1.0 and out[1, 2] == 1.0  # 0.1 and 0.05 below: left alone
    assert st.bounds(np.minimum(pair + 0.1, 1.0), pair) is None   # nothing lowered: no bound
    assert st.bounds(None, pair) is None
    assert st.bounds(limit, None)[1, 2] == 1.0 and st.bounds(limit, None)[0, 1] == 0.4


def test_one_object_grows_as_adaptive_and_runs_no_second_pass():
    img, seeds = _ramp_scene()
    seeds[seeds == 2] = 9
    grower = SeedGrower(img, method="adaptive-selftrain")
    out = grower.grow(seeds, background=9)
    assert grower._body.last_limit is None
    assert np.array_equal(out, grow_from_seeds(img, seeds, background=9, method="adaptive"))


def test_the_second_pass_is_the_adaptive_grow_with_the_first_pass_bounds():
    img, seeds = _ramp_scene()
    grower = SeedGrower(img, method="adaptive-selftrain")
    out = grower.grow(seeds)
    limit = grower._body.last_limit
    assert limit is not None and limit[0, 1] < 0.6         # the regions' middles look like neither
    by_hand = SeedGrower(img, method="adaptive")
    first = by_hand.grow(seeds)
    assert by_hand._pair[0, 1] > limit[0, 1] + st.TRUST_DROP   # the seeds alone trusted it more
    by_hand.pair_limit = limit
    by_hand.reset_front()
    assert np.array_equal(out, by_hand.grow(seeds))
    assert first.shape == out.shape


def test_the_default_is_unchanged_by_the_hook():
    img, seeds = _ramp_scene()
    plain = SeedGrower(img, method="adaptive").grow(seeds)
    SeedGrower(img, method="adaptive-selftrain").grow(seeds)       # no state shared
    bounded = SeedGrower(img, method="adaptive")
    bounded.pair_limit = np.ones((2, 2))                            # min(pair, 1) = pair
    assert np.array_equal(plain, bounded.grow(seeds))
    assert np.array_equal(plain, SeedGrower(img, method="adaptive").grow(seeds))


def test_a_continued_regrow_and_reset_front_as_adaptive_does():
    img, seeds = _ramp_scene()
    grower = SeedGrower(img, method="adaptive-selftrain")
    grower.grow(seeds)
    more = seeds.copy()
    more[3, 30, 10] = 1                                    # one voxel: the front continues
    grower.grow(more)
    assert grower.last_was_incremental
    grower.reset_front()
    again = grower.grow(more)
    assert not grower.last_was_incremental
    assert np.array_equal(again, SeedGrower(img, method="adaptive-selftrain").grow(more))


def test_big_volumes_take_the_first_pass_on_a_coarse_grid(monkeypatch):
    monkeypatch.setattr(st, "COARSE_ABOVE", 2000)       # the ramp scene (15 360 voxels) is big
    img, seeds = _ramp_scene()
    grower = SeedGrower(img, method="adaptive-selftrain")
    body = grower._body
    assert body.factor == (1, 2, 2) and body.coarse._grid == (6, 20, 32)   # z: 6 // 4 = 1
    out = grower.grow(seeds)
    limit = body.last_limit
    assert limit is not None and limit.shape == (2, 2) and limit[0, 1] < 1.0
    by_hand = SeedGrower(img, method="adaptive")
    by_hand.pair_limit = limit                           # one full-grid grow with those bounds
    assert np.array_equal(out, by_hand.grow(seeds))
    grower.reset_front()
    assert np.array_equal(grower.grow(seeds), out)       # a function of the seeds alone
