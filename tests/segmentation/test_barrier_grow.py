"""A per-object barrier in the grow (``SeedGrower.grow(barrier=...)``): voxels cut from an object
V are barred for V alone — V never takes them back, nor grows through them, while a new object
seeded there, a neighbour or the background may take them.

Before, the editor could only *lock* the cut for every object (a kept label): a new object seeded
in the cut left it a hole (VIEWER2 measured 173 such voxels, note11 item (e)).

The scene: object V (bright) beside its neighbour N (dimmer), background around, and a fourth
object M far away (so that ``adaptive-walk``'s walk runs: it needs three objects).  The cut is
V's strip along N."""

import numpy as np
import pytest
from tagcast.segmentation.errors import SegmentationError
from tagcast.segmentation.grow import BARRIER_METHODS, SeedGrower, barred_labels

V, N, W, M, BG = 3, 5, 7, 11, 9


def _scene():
    rng = np.random.default_rng(1)
    img = np.zeros((8, 40, 56), np.float32)
    img[:, 8:32, 8:24] = 100.0        # V
    img[:, 8:32, 24:40] = 60.0        # N, touching V
    img[:, 10:30, 46:54] = 160.0      # M, far from both
    img += rng.normal(0, 4, img.shape).astype(np.float32)
    seeds = np.zeros(img.shape, np.int16)
    seeds[4, 20, 12] = V
    seeds[4, 20, 32] = N
    seeds[4, 20, 50] = M
    seeds[4, 2, 2] = BG
    seeds[4, 37, 44] = BG
    cut = np.zeros(img.shape, bool)
    cut[:, 8:32, 18:24] = True          # V's strip next to N
    return img, seeds, cut


def _barrier(cut):
    return np.where(cut, V, 0).astype(np.int16)


@pytest.mark.parametrize("method", BARRIER_METHODS)
def test_the_barred_object_never_takes_its_cut_back(method):
    img, seeds, cut = _scene()
    g = SeedGrower(img, method=method)
    free = g.grow(seeds, background=BG)
    assert (free[cut] == V).sum() > 0.5 * cut.sum()   # without it V floods its strip again
    out = g.grow(seeds, background=BG, barrier=_barrier(cut))
    assert int((out[cut] == V).sum()) == 0
    assert (out == V).sum() > 0.5 * (~cut & (img > 80) & (img < 130)).sum()  # V still grows


@pytest.mark.parametrize("method", BARRIER_METHODS)
def test_a_new_object_seeded_in_the_cut_takes_it(method):
    img, seeds, cut = _scene()
    seeds[4, 20, 20] = W
    out = SeedGrower(img, method=method).grow(seeds, background=BG, barrier=_barrier(cut))
    assert int((out[cut] == V).sum()) == 0
    assert (out[cut] == W).sum() > 0.8 * cut.sum()   # was: a locked hole (0 of them)


@pytest.mark.parametrize("method", [m for m in ("adaptive", "growcut", "sobel-watershed",
                                                "adaptive-walk") if m in BARRIER_METHODS])
def test_a_neighbour_may_take_the_cut(method):
    img, seeds, cut = _scene()
    out = SeedGrower(img, method=method).grow(seeds, background=BG, barrier=_barrier(cut))
    assert (out[cut] == N).sum() > 0.5 * cut.sum()


@pytest.mark.parametrize("method", BARRIER_METHODS)
def test_no_barrier_changes_nothing(method):
    img, seeds, _ = _scene()
    plain = SeedGrower(img, method=method).grow(seeds, background=BG)
    g = SeedGrower(img, method=method)
    np.testing.assert_array_equal(g.grow(seeds, background=BG, barrier=None), plain)
    g.reset_front()
    np.testing.assert_array_equal(
        g.grow(seeds, background=BG, barrier=np.zeros(img.shape, np.int16)), plain)
    # a barrier on a value nobody seeds bars nothing
    g.reset_front()
    np.testing.assert_array_equal(
        g.grow(seeds, background=BG, barrier=np.full(img.shape, 99, np.int16)), plain)


def test_a_seed_on_a_barred_voxel_stays_its_object():
    img, seeds, cut = _scene()
    seeds[4, 20, 20] = V                # the user's newer word: this voxel is V
    out = SeedGrower(img, method="adaptive").grow(seeds, background=BG, barrier=_barrier(cut))
    assert out[4, 20, 20] == V
    assert int((out[cut] == V).sum()) == 1


def test_the_flood_does_not_pass_through_the_barred_voxels():
    """A wall of V's cut across V: V's front cannot cross it, so V's far side goes to others."""
    rng = np.random.default_rng(2)
    img = rng.normal(0, 2, (1, 30, 60)).astype(np.float32)
    img[:, 10:20, 5:55] += 100.0         # one bright bar
    seeds = np.zeros(img.shape, np.int16)
    seeds[0, 15, 8] = V
    seeds[0, 2, 2] = BG
    seeds[0, 15, 52] = N                 # another object at the bar's far end
    wall = np.zeros(img.shape, bool)
    wall[:, :, 28:30] = True
    out = SeedGrower(img, method="growcut").grow(seeds, background=BG,
                                                 barrier=np.where(wall, V, 0))
    assert int((out[:, :, 30:] == V).sum()) == 0
    assert (out[:, 10:20, 5:28] == V).mean() > 0.9


def test_a_changed_barrier_is_a_full_grow_and_equals_a_fresh_grower():
    img, seeds, cut = _scene()
    seeds[4, 18:23, 10:15] = V             # a stroke of V, so one voxel more needs no refit
    g = SeedGrower(img, method="adaptive")
    g.grow(seeds, background=BG, barrier=_barrier(cut))
    seeds[4, 30, 12] = V                   # a stroke added: the front may continue …
    same = g.grow(seeds, background=BG, barrier=_barrier(cut))
    assert g.last_was_incremental
    assert int((same[cut] == V).sum()) == 0
    half = cut.copy()
    half[:, :20] = False                   # … but not with another barrier
    out = g.grow(seeds, background=BG, barrier=_barrier(half))
    assert not g.last_was_incremental
    fresh = SeedGrower(img, method="adaptive").grow(seeds, background=BG,
                                                    barrier=_barrier(half))
    np.testing.assert_array_equal(out, fresh)


@pytest.mark.parametrize("method", ["auto", "vote", "adaptive-selftrain"])
def test_a_method_that_cannot_honour_a_barrier_refuses_it(method):
    img, seeds, cut = _scene()
    g = SeedGrower(img, method=method)
    with pytest.raises(SegmentationError, match="cannot keep an object out of its cut voxels"):
        g.grow(seeds, background=BG, barrier=_barrier(cut))
    g.grow(seeds, background=BG, barrier=np.zeros(img.shape, np.int16))   # bars nothing: fine


def test_a_barrier_of_the_wrong_shape_is_refused():
    img, seeds, _ = _scene()
    with pytest.raises(SegmentationError, match="barrier"):
        SeedGrower(img).grow(seeds, background=BG, barrier=np.zeros((2, 2), np.int16))


def test_barred_labels_are_label_indices():
    barrier = np.array([[[0, 3, 9, 4]]])
    assert barred_labels(barrier, [3, 5, 9]).tolist() == [-1, 0, 2, -1]
    assert barred_labels(np.zeros((1, 1, 4), int), [3]) is None
    assert barred_labels(None, [3]) is None


def test_the_watershed_refloods_what_the_barred_object_took_from_the_others():
    """skimage's watershed takes one mask for all markers: it floods without the barrier, then
    each voxel V took although barred for V is flooded again from the other labels only — here
    N, beside it; a cut voxel only V touches stays 0."""
    from tagcast.segmentation.grow_watershed import reflood_barred

    flood = np.array([[[1, 1, 1, 2, 2]]], np.int32)        # V = label index 0 (flood 1), N = 1
    relief = np.zeros(flood.shape)
    barred = np.array([-1, 0, 0, -1, -1], np.int32)       # V's voxels 1 and 2 are barred for V
    seeds = np.zeros(flood.shape, bool)
    free = np.ones(flood.shape, bool)
    out = reflood_barred(flood, relief, barred, seeds, free)
    assert out.ravel().tolist() == [1, 2, 2, 2, 2]         # N took them, V keeps its unbarred one
    alone = np.array([[[1, 1, 1, 1, 1]]], np.int32)
    assert reflood_barred(alone, relief, barred, seeds, free).ravel().tolist() == [1, 0, 0, 1, 1]
