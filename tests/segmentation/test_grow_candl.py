"""The ``"candl"`` grow: ``"vote"``'s majority, kept only on objects the helpers draw as adaptive does."""

import numpy as np
import pytest
from tagcast.segmentation import GROW_METHODS, SeedGrower, SegmentationError, grow_from_seeds
from tagcast.segmentation import grow_candl as gl
from tagcast.segmentation import grow_vote as gv
from tests.segmentation.test_grow_auto import _halves as _auto_halves


def _halves(noise=20.0):
    return _auto_halves(n=24, depth=6, noise=noise)


def test_candl_is_listed():
    assert "candl" in GROW_METHODS
    assert 0.0 < gl.TRUST < 1.0


def test_trusted_values_on_arrays_known_by_hand():
    base = np.array([1, 1, 1, 1, 2, 2, 0, 0])
    first = np.array([1, 1, 1, 0, 0, 0, 2, 2])    # object 1: Dice 6/7; object 2: 0
    second = np.array([1, 1, 1, 1, 2, 0, 0, 0])   # object 1: 1.0; object 2: 2/3
    assert gl.trusted_values(base, (first, second), [0, 1, 2], trust=0.8) == {1}
    assert gl.trusted_values(base, (first, second), [1, 2], trust=0.0) == {1, 2}
    assert gl.trusted_values(base, (first, second), [1, 2], trust=0.9) == set()


def test_the_gate_keeps_adaptive_where_a_label_is_not_trusted():
    base = np.array([[1, 1, 1, 1, 2, 2, 2, 0, 0, 0]])
    # the helpers agree: 1's rim voxel 3 → 0 (1 trusted: kept), and all of 2 → 0 (2 drawn
    # wholly otherwise: not trusted, so adaptive's 2 stands)
    helper = np.array([[1, 1, 1, 0, 0, 0, 0, 0, 0, 0]])
    votes, taken = gl.gated_majority(base, helper, helper.copy(), trust=0.8)
    assert votes.tolist() == [[1, 1, 1, 0, 2, 2, 2, 0, 0, 0]]
    assert taken.tolist() == [[False, False, False, True] + [False] * 6]
    # trust 0 is the plain majority of "vote"
    plain, _ = gv.majority(base, helper, helper)
    assert np.array_equal(gl.gated_majority(base, helper, helper.copy(), trust=0.0)[0], plain)


def test_the_grow_is_the_gated_vote_of_the_three_members():
    img, seeds = _halves()
    members = [grow_from_seeds(img, seeds, background=9, method=m) for m in gv.MEMBERS]
    votes, taken = gl.gated_majority(*members)
    want = gv.return_islands(votes, members[0], taken, seeds, 9)
    out = grow_from_seeds(img, seeds, background=9, method="candl")
    assert np.array_equal(out, want)
    assert out.dtype == seeds.dtype


def test_trust_zero_is_vote_and_trust_above_one_is_adaptive():
    img, seeds = _halves(noise=40.0)
    values = [3, 9]
    lax = gl.CandlGrow(SeedGrower, img, trust=0.0).grow(seeds, values, None, background=9)
    assert np.array_equal(lax, grow_from_seeds(img, seeds, background=9, method="vote"))
    strict = gl.CandlGrow(SeedGrower, img, trust=1.01).grow(seeds, values, None, background=9)
    assert np.array_equal(strict, grow_from_seeds(img, seeds, background=9, method="adaptive"))


def test_a_helper_that_floods_an_object_does_not_outvote_adaptive(monkeypatch):
    """The case the gate is for: both helpers give the object's voxels to the background (as
    the watershed's background marker does on the brain MR lesion at round 0); "vote" follows
    them, "candl" keeps adaptive's object."""
    img, seeds = _halves(noise=5.0)
    adaptive = grow_from_seeds(img, seeds, background=9, method="adaptive")
    assert np.count_nonzero(adaptive == 3) > 1000
    flooded = np.where(seeds == 3, 3, 0).astype(adaptive.dtype)   # only the seeds stay 3
    monkeypatch.setattr(gv.VoteGrow, "_helper_labels",
                        lambda self, s, **kw: [flooded.copy(), flooded.copy()])
    values = [3, 9]
    vote = gv.VoteGrow(SeedGrower, img).grow(seeds, values, None, background=9)
    assert np.count_nonzero(vote == 3) == np.count_nonzero(seeds == 3)
    mine = gl.CandlGrow(SeedGrower, img).grow(seeds, values, None, background=9)
    assert np.array_equal(mine, adaptive)


@pytest.mark.parametrize("noise", [5.0, 30.0, 60.0])
def test_seeds_never_change_label_and_mask_and_labels_wall_in(noise):
    img, seeds = _halves(noise=noise)
    mask = np.ones(img.shape, bool)
    mask[:, :, :2] = False
    labels = np.zeros(img.shape, np.int16)
    labels[:, 10:14, 6:9] = 40
    out = grow_from_seeds(img, seeds, background=9, method="candl", mask=mask, labels=labels)
    at = seeds != 0
    assert np.all(out[at] == np.where(seeds[at] == 9, 0, seeds[at]))
    assert np.all(out[~mask] == 0)
    assert np.all(out[labels == 40] == 40)


def test_a_continued_front_then_reset_is_a_fresh_grow_voxel_for_voxel():
    img, seeds = _halves(noise=40.0)
    grower = SeedGrower(img, method="candl")
    grower.grow(seeds, background=9)
    more = seeds.copy()
    more[2, 10:12, 8:10] = 3
    grower.grow(more, background=9)
    assert grower.last_was_incremental
    grower.reset_front()
    assert np.array_equal(grower.grow(more, background=9),
                          SeedGrower(img, method="candl").grow(more, background=9))


def test_bad_input_is_one_line():
    img, seeds = _halves()
    grower = SeedGrower(img, method="candl")
    with pytest.raises(SegmentationError, match="seeds are empty"):
        grower.grow(np.zeros_like(seeds))
    with pytest.raises(SegmentationError, match="background value 4"):
        grower.grow(seeds, background=4)
    with pytest.raises(SegmentationError, match="no seeds inside the mask"):
        SeedGrower(img, method="candl", mask=seeds == 0).grow(seeds)


def test_cli_and_api(tmp_path, capsys):
    import nibabel as nib
    import tagcast
    from tagcast.cli.main import main

    img, seeds = _halves()
    want = grow_from_seeds(img, seeds, background=9, method="candl")
    assert np.array_equal(tagcast.grow(img, seeds, background=9, method="candl"), want)
    paths = {}
    for name, data in (("img", img.transpose(2, 1, 0)), ("seeds", seeds.transpose(2, 1, 0)),
                       ("empty", np.zeros(seeds.shape[::-1], np.int16))):
        paths[name] = str(tmp_path / f"{name}.nii.gz")
        nib.save(nib.Nifti1Image(np.ascontiguousarray(data), np.eye(4)), paths[name])
    out = tmp_path / "out.nii.gz"
    assert main(["grow", paths["img"], "--seeds", paths["seeds"], "-o", str(out),
                 "--background", "9", "--method", "candl"]) == 0
    got = np.asarray(nib.load(str(out)).dataobj).transpose(2, 1, 0)
    assert np.array_equal(got, want) and set(np.unique(got).tolist()) == {0, 3}
    capsys.readouterr()
    bad = tmp_path / "bad.nii.gz"
    assert main(["grow", paths["img"], "--seeds", paths["empty"], "-o", str(bad),
                 "--method", "candl"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tagcast: error:") and len(err.strip().splitlines()) == 1, err
    assert not bad.exists()
