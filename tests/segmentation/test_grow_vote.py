"""The ``"vote"`` grow: the voxel-wise majority of adaptive, sobel-watershed and growcut."""

import numpy as np
import pytest
from tagcast.segmentation import GROW_METHODS, SeedGrower, grow_from_seeds
from tagcast.segmentation import grow_vote as gv
from tests.segmentation.test_grow_auto import _halves as _auto_halves


def _halves(n=24, depth=6, noise=20.0):
    """test_grow_auto's halves, noisier: object 3 on the dark left, background 9 on the right."""
    return _auto_halves(n=n, depth=depth, noise=noise)


def test_vote_is_listed():
    assert "vote" in GROW_METHODS
    assert gv.MEMBERS == ("adaptive", "sobel-watershed", "growcut")


def test_the_majority_rule_on_a_small_array_known_by_hand():
    base = np.array([[1, 1, 2, 2, 0, 5]])
    first = np.array([[1, 2, 3, 0, 0, 7]])
    second = np.array([[1, 2, 4, 0, 5, 8]])
    votes, taken = gv.majority(base, first, second)
    # column by column: all agree; the other two agree on 2 (taken); all three differ → base;
    # the other two agree on 0 (taken); only one differs from base → base; all differ → base
    assert votes.tolist() == [[1, 2, 2, 0, 0, 5]]
    assert taken.tolist() == [[False, True, False, True, False, False]]


def test_a_taken_island_without_a_seed_of_its_value_goes_back_to_adaptive():
    base = np.zeros((1, 5, 8), np.int16)
    base[0, :, 4:] = 2
    other = base.copy()
    other[0, 0, 0] = 2          # cut off from every seed of 2: back to base's 0
    other[0, 2, 3] = 2          # touches the 2 region that holds the seed of 2: kept
    seeds = np.zeros_like(base)
    seeds[0, 2, 1], seeds[0, 2, 6] = 9, 2
    votes, taken = gv.majority(base, other, other)
    assert taken.sum() == 2
    out = gv.return_islands(votes, base, taken, seeds, background=9)
    want = base.copy()
    want[0, 2, 3] = 2
    assert np.array_equal(out, want)


def test_the_grow_is_the_vote_of_the_three_members():
    img, seeds = _halves()
    members = [grow_from_seeds(img, seeds, background=9, method=m) for m in gv.MEMBERS]
    votes, taken = gv.majority(*members)
    want = gv.return_islands(votes, members[0], taken, seeds, 9)
    out = grow_from_seeds(img, seeds, background=9, method="vote")
    assert np.array_equal(out, want)
    assert out.dtype == seeds.dtype


@pytest.mark.parametrize("noise", [5.0, 30.0, 60.0])
def test_seeds_never_change_label_and_mask_and_labels_wall_in(noise):
    img, seeds = _halves(noise=noise)
    mask = np.ones(img.shape, bool)
    mask[:, :, :2] = False
    labels = np.zeros(img.shape, np.int16)
    labels[:, 10:14, 6:9] = 40          # an object no seed carries: kept, not grown into
    out = grow_from_seeds(img, seeds, background=9, method="vote", mask=mask, labels=labels)
    at = seeds != 0
    assert np.all(out[at] == np.where(seeds[at] == 9, 0, seeds[at]))
    assert np.all(out[~mask] == 0)
    assert np.all(out[labels == 40] == 40)


def test_a_continued_front_then_reset_is_a_fresh_grow_voxel_for_voxel():
    img, seeds = _halves(noise=40.0)
    grower = SeedGrower(img, method="vote")
    grower.grow(seeds, background=9)
    more = seeds.copy()
    more[2, 10:12, 8:10] = 3             # a correction stroke
    grower.grow(more, background=9)
    assert grower.last_was_incremental
    grower.reset_front()
    assert np.array_equal(grower.grow(more, background=9),
                          SeedGrower(img, method="vote").grow(more, background=9))


def test_a_big_volume_grows_the_helpers_on_a_coarse_grid():
    img, seeds = _halves(noise=2.0)
    body = gv.VoteGrow(SeedGrower, img, coarse_above=img.size // 8)
    assert body.factor == (1, 2, 2)
    assert all(g.shape == (6, 12, 12) for g in body.helpers.values())
    values = [3, 9]
    out = body.grow(seeds, values, None, background=9)
    at = seeds != 0
    assert np.all(out[at] == np.where(seeds[at] == 9, 0, seeds[at]))
    # a clean two-region image: the coarse helpers agree with adaptive everywhere that counts
    assert np.array_equal(out, grow_from_seeds(img, seeds, background=9))
