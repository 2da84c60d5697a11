"""The "adaptive" grow (the default's first stage since session 10): seeds keep their label, it is deterministic, its models
follow the seeds, and it beats the old default (geodesic) under the correction protocol."""

import sys
from pathlib import Path

import numpy as np
from tagcast.segmentation import GROW_DEFAULT_METHOD, SeedGrower, grow_from_seeds
from tagcast.segmentation import grow_models as gm

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from benchmarks import grow_cases as gc  # noqa: E402
from benchmarks import interactive_bench as ib  # noqa: E402


def _noisy_scene(seed=0):
    rng = np.random.default_rng(seed)
    img = rng.normal(50, 20, (10, 30, 30)).astype(np.float32)
    img[:, 8:20, 8:20] += 60
    seeds = np.zeros(img.shape, np.int32)
    pick = rng.random(img.shape) < 0.02
    seeds[pick] = rng.integers(1, 5, pick.sum())   # 1..4; 4 is the background
    return img, seeds


def test_the_default_is_adaptive_then_the_walk():
    # adaptive-walk passed JUDGE8 (session 10): adaptive's flood, then the band walk; adaptive
    # stays selectable and is the first stage of the default
    assert GROW_DEFAULT_METHOD == "adaptive-walk"


def test_no_seed_voxel_changes_label_even_when_seeds_contradict_the_image():
    img, seeds = _noisy_scene()
    out = grow_from_seeds(img, seeds, background=4)
    at = seeds > 0
    np.testing.assert_array_equal(out[at], np.where(seeds[at] == 4, 0, seeds[at]))


def test_deterministic_and_incremental_after_a_small_stroke():
    img, seeds = _noisy_scene(1)
    a = grow_from_seeds(img, seeds, background=4)
    b = grow_from_seeds(img, seeds, background=4)
    np.testing.assert_array_equal(a, b)
    grower = SeedGrower(img)
    grower.grow(seeds, background=4)
    more = seeds.copy()
    more[5, 2, 2] = 1 if more[5, 2, 2] == 0 else more[5, 2, 2]
    grower.grow(more, background=4)
    assert grower.last_was_incremental           # one voxel more: the models stay as fitted
    many = seeds.copy()
    many[:, 12:16, 12:16] = 2                     # object 2's seeds grow > 1.5×: refit
    grower.grow(many, background=4)
    assert not grower.last_was_incremental


def test_margin_is_zero_where_models_overlap_and_for_the_background():
    centres = np.tile(np.arange(64, dtype=float) + 0.5, (1, 1))
    bins = np.array([[10, 11, 10, 11, 40, 41, 5, 60]])
    labels = np.array([0, 0, 1, 1, 2, 2, 3, 3])      # 0 and 1 alike; 3 is the background
    t = gm.margin_tables(bins, labels, 4, centres, 1.0, free=[3], weights=(1.0,))
    assert np.all(t[3] == 0)
    assert np.all(t[0, 0, 8:14] == 0) and np.all(t[1, 0, 8:14] == 0)   # indistinguishable
    assert t[0, 0, 40] < -1 and t[2, 0, 10] < -1 and t[2, 0, 40] == 0  # separated: a cost


def test_beats_the_old_default_under_the_correction_protocol():
    case = gc.touching_case(n=32)
    new = ib.run_protocol(ib._tagcast("adaptive"), case, rounds=3, noc_cap=3, extend=False)
    old = ib.run_protocol(ib._tagcast("geodesic"), case, rounds=3, noc_cap=3, extend=False)
    # measured (26 neighbours): 0.761 -> 0.937 against 0.707 -> 0.675
    assert new["dice"][-1] > old["dice"][-1] + 0.1 and new["dice"][0] > old["dice"][0]
    assert new["seed_changes"] == 0


def test_neighbourhoods_and_a_26_connected_grow_keep_seeds(monkeypatch):
    from tagcast.segmentation import grow as grow_module
    from tagcast.segmentation import grow_kernels as gk

    for conn, count in ((6, 6), (18, 18), (26, 26)):
        offs, lens = gk.neighbour_offsets((1.0, 1.0, 2.0), conn)
        assert offs.shape == (count, 3) and np.all(lens >= 1.0)
    offs, lens = gk.neighbour_offsets((1.0, 1.0, 2.0), 26)
    assert lens.max() == np.sqrt(1 + 1 + 4)            # a corner step across the 2 mm axis
    img, seeds = _noisy_scene(2)
    assert grow_module.CONNECTIVITY == 26       # the default since the faster front
    more = grow_from_seeds(img, seeds, background=4)
    monkeypatch.setattr(grow_module, "CONNECTIVITY", 6)
    six = grow_from_seeds(img, seeds, background=4)
    np.testing.assert_array_equal(SeedGrower(img, connectivity=6).grow(seeds, background=4), six)
    at = seeds > 0
    np.testing.assert_array_equal(more[at], six[at])     # seeds keep their label either way
    assert np.mean(more == six) > 0.5 and not np.array_equal(more, six)  # measured 0.68


def test_an_accepted_objects_seeds_still_feed_the_models_of_a_correction(totalseg_dir):
    """Spleen and liver of the shared real CT grown, the spleen accepted (its voxels kept),
    then one corrective liver disc: with the spleen's seeds as model-only seeds the liver is
    grown against a spleen model, as a fresh Grow of every seed is; without them it leaks."""
    from tagcast.io import load_labels, load_volume

    vol = load_volume(str(totalseg_dir / "example_ct_sm.nii.gz"))
    full = load_labels(str(totalseg_dir / "example_seg.nii.gz"), like=vol).original()
    truth = np.where(full == 1, 1, np.where(full == 5, 2, 0))     # spleen 1, liver 2
    seeds = gc.draw_seeds(truth, occupied=full > 0)
    def grower():
        return SeedGrower(vol.data, spacing=tuple(vol.spacing))

    first = grower().grow(seeds, background=gc.BACKGROUND)
    corrected, added = ib.add_corrections(seeds, first, truth, [2], tuple(vol.spacing),
                                          ib._disc_offsets(tuple(vol.spacing)))
    assert added == 1
    kept = np.where(first == 1, 1, 0).astype(np.int16)           # the accepted spleen
    no_spleen = np.where(corrected == 1, 0, corrected)
    old = grower().grow(no_spleen, background=gc.BACKGROUND, labels=kept)
    new = grower().grow(corrected, background=gc.BACKGROUND, labels=kept, model_only=(1,))
    fresh = grower().grow(corrected, background=gc.BACKGROUND)

    def liver(out):
        return float(ib.dice_per_object(out, truth, [2])[0])
    np.testing.assert_array_equal(new == 1, first == 1)          # the spleen stays as accepted
    assert np.all(new[corrected == 2] == 2)                      # no seed changes label
    assert liver(new) >= liver(fresh) - 0.01 and liver(new) > liver(old) + 0.02
