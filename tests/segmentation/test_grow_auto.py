"""The ``"auto"`` grow (a choice by seed cross-validation) and the ``"sobel-watershed"`` method."""

import numpy as np
import pytest
from tagcast.segmentation import GROW_METHODS, SeedGrower, SegmentationError, grow_from_seeds
from tagcast.segmentation import grow_auto as ga


def _halves(n=24, depth=6, noise=3.0):
    """Dark left, bright right; object 3 on the left (two strokes), background 9 on the right
    (two strokes) — each value has two strokes, so every fold holds one of each out."""
    rng = np.random.default_rng(1)
    img = np.zeros((depth, n, n), np.float32)
    img[..., n // 2:] = 100.0
    img += rng.normal(0, noise, img.shape).astype(np.float32)
    seeds = np.zeros(img.shape, np.int16)
    seeds[1, 4:6, 3:5] = 3
    seeds[4, 18:20, 3:5] = 3
    seeds[1, 4:6, 19:21] = 9
    seeds[4, 18:20, 19:21] = 9
    return img, seeds


def test_both_methods_are_listed():
    assert "auto" in GROW_METHODS and "sobel-watershed" in GROW_METHODS
    assert "adaptive" in ga.CANDIDATES and "sobel-watershed" in ga.CANDIDATES


def test_sobel_watershed_is_the_benchmark_peer():
    """skimage's watershed on skimage's Sobel gradient, background value → 0: the peer."""
    from skimage.filters import sobel
    from skimage.segmentation import watershed

    img, seeds = _halves(noise=20.0)
    peer = watershed(sobel(img), markers=seeds)
    peer = np.where(peer == 9, 0, peer)
    out = grow_from_seeds(img, seeds, background=9, method="sobel-watershed")
    assert np.array_equal(out, peer)


@pytest.mark.parametrize("method", ["sobel-watershed", "auto"])
def test_seeds_keep_their_value_and_mask_and_labels_wall_in(method):
    img, seeds = _halves(noise=30.0)
    mask = np.ones(img.shape, bool)
    mask[:, :, :2] = False
    labels = np.zeros(img.shape, np.int16)
    labels[:, 10:14, 6:9] = 40          # an object no seed carries: kept, not grown into
    out = grow_from_seeds(img, seeds, background=9, method=method, mask=mask, labels=labels)
    at = seeds != 0
    assert np.all(out[at] == np.where(seeds[at] == 9, 0, seeds[at]))
    assert np.all(out[~mask] == 0)
    assert np.all(out[labels == 40] == 40)
    over = grow_from_seeds(img, seeds, background=9, method=method, labels=labels,
                           overwrite=True)
    assert not np.any(over == 40)        # overwrite: grown over like the other methods


def test_model_only_seeds_do_not_grow_in_the_watershed():
    img, seeds = _halves()
    seeds[3, 12, 12] = 5
    grower = SeedGrower(img, method="sobel-watershed")
    out = grower.grow(seeds, background=9, model_only=(5,))
    assert not np.any(out == 5)


def test_the_choice_is_a_function_of_the_seeds_not_of_history(monkeypatch):
    img, seeds = _halves(noise=25.0)
    other = seeds.copy()
    other[2, 10, 10] = 3
    fresh = SeedGrower(img, method="auto")
    want = fresh.grow(seeds, background=9)
    used = SeedGrower(img, method="auto")
    used.grow(other, background=9)          # another history first
    used.grow(other[:, ::-1].copy(), background=9)
    used.grow(seeds, background=9)
    assert used._body.last_choice == fresh._body.last_choice
    assert used._body.last_scores == fresh._body.last_scores
    used.reset_front()                      # Grow (the viewer's exact grow): as a fresh grower
    assert np.array_equal(used.grow(seeds, background=9), want)
    # the same inputs again: the cached choice, no fold grown
    calls = []
    monkeypatch.setattr(ga, "fold_scores", lambda *a, **k: calls.append(1) or {})
    used.reset_front()
    assert np.array_equal(used.grow(seeds, background=9), want)
    assert calls == [] and not used.last_was_incremental


def test_a_re_grow_after_added_strokes_continues_the_chosen_front_and_reset_makes_it_exact():
    """As the chosen method alone: after a stroke is added the re-grow continues its front
    (the viewer then asks for the exact grow), and after reset_front it is a fresh grow."""
    img, seeds = _halves(noise=25.0)
    grower = SeedGrower(img, method="auto")
    grower.grow(seeds, background=9)
    more = seeds.copy()
    more[3, 10, 4:6] = 3
    grower.grow(more, background=9)
    alone = SeedGrower(img, method=grower._body.last_choice)
    alone.grow(seeds, background=9)
    assert np.array_equal(grower.grow(more, background=9), alone.grow(more, background=9))
    assert grower.last_was_incremental == alone.last_was_incremental
    grower.reset_front()
    assert np.array_equal(grower.grow(more, background=9),
                          grow_from_seeds(img, more, background=9, method="auto"))
    assert not grower.last_was_incremental


def test_strokes_and_folds():
    seeds = np.zeros((4, 10, 10), np.int16)
    seeds[0, 0:2, 0:2] = 3          # stroke 0 of 3
    seeds[1, 2, 2] = 3              # touches it diagonally (26 neighbours): the same stroke
    seeds[3, 8, 8] = 3              # stroke 1 of 3
    seeds[2, 5, 5] = 7              # one stroke only: never held out
    strokes = ga.seed_strokes(seeds, [3, 7])
    assert [len(s) for s in strokes[3]] == [5, 1] and len(strokes[7]) == 1
    folds = ga.folds_of(strokes, folds=3)
    assert len(folds) == 2 and all(set(f) == {3} for f in folds)
    assert folds[0][3].size == 5 and folds[1][3].size == 1
    assert ga.folds_of(ga.seed_strokes(seeds, [7]), folds=3) == []


def test_ties_go_to_adaptive_and_nothing_to_hold_out_means_adaptive():
    assert ga.pick({"adaptive": 0.9, "sobel-watershed": 0.9}) == "adaptive"
    beaten = 0.9 + ga.MARGIN + 0.01
    assert ga.pick({"adaptive": 0.9, "sobel-watershed": beaten}) == "sobel-watershed"
    assert ga.pick({"adaptive": 0.9, "sobel-watershed": 0.9 + ga.MARGIN}) == "adaptive"
    img, seeds = _halves()
    single = np.zeros_like(seeds)
    single[1, 4, 4], single[1, 4, 20] = 3, 9
    grower = SeedGrower(img, method="auto")
    grower.grow(single, background=9)
    assert grower._body.last_choice == "adaptive" and grower._body.last_scores is None


class _Wrong:
    """A stand-in candidate that gives every voxel to the first object value."""

    def reset_front(self):
        pass

    def grow(self, seeds, *, background=None, **kw):
        vals = [int(v) for v in np.unique(seeds) if v and v != background]
        return np.full(seeds.shape, vals[0], seeds.dtype)


def test_the_cross_validation_picks_the_method_that_is_right():
    """On the halves every left-out background stroke is right for the real method and wrong
    for a method that floods everything with the object: the folds see it."""
    img, seeds = _halves()
    real = SeedGrower(img, method="adaptive")
    strokes = ga.seed_strokes(seeds, [3, 9])
    scores = ga.cv_scores({"adaptive": real, "wrong": _Wrong()}, seeds,
                          ga.folds_of(strokes), background=9, kw={})
    assert scores["adaptive"] == 1.0 and scores["wrong"] == 0.5
    assert ga.pick(scores) == "adaptive"
    assert ga.pick({"adaptive": scores["wrong"], "wrong": scores["adaptive"]}) == "wrong"


@pytest.mark.parametrize("name, right", [("lesion in organ", "sobel-watershed"),
                                         ("touching equal mean", "adaptive")])
def test_auto_picks_the_method_that_is_clearly_right(name, right, monkeypatch):
    """grow_cases' lesion at 24³ with its initial seeds: the watershed's Dice is 0.07 above the
    adaptive grow's and the folds rank it first (left-out strokes 1.0 against 0.89: picked at a
    margin of 0.05; the kept MARGIN asks for more evidence than these 9 strokes give); on the
    touching objects of equal mean the adaptive grow is 0.2 above and is picked (1.0 against
    0.5).  The grow is then the picked method's grow."""
    monkeypatch.setattr(ga, "MARGIN", 0.05)
    from benchmarks import grow_cases as gc
    from benchmarks.interactive_bench import BG, dice_per_object

    img, truth, spacing, occupied = gc.SYNTHETIC[name](n=24)
    seeds = gc.draw_seeds(truth, occupied=occupied)
    ids = [int(i) for i in np.unique(truth) if i]
    dice = {m: dice_per_object(grow_from_seeds(img, seeds, background=BG, spacing=spacing,
                                               method=m), truth, ids).mean()
            for m in ga.CANDIDATES}
    other = next(m for m in ga.CANDIDATES if m != right)
    assert dice[right] > dice[other] + 0.05, dice         # one method is clearly right
    grower = SeedGrower(img, spacing=spacing, method="auto")
    out = grower.grow(seeds, background=BG)
    assert grower._body.last_choice == right, (grower._body.last_scores, dice)
    assert np.array_equal(out, grow_from_seeds(img, seeds, background=BG, spacing=spacing,
                                               method=right))


@pytest.mark.parametrize("method", ["auto", "sobel-watershed", "vote", "adaptive-selftrain"])
def test_bad_input_is_one_line(method):
    """The methods grown by their own modules refuse bad input as the others do."""
    img, seeds = _halves()
    grower = SeedGrower(img, method=method)
    with pytest.raises(SegmentationError, match="seeds are empty"):
        grower.grow(np.zeros_like(seeds))
    with pytest.raises(SegmentationError, match="background value 4"):
        grower.grow(seeds, background=4)
    with pytest.raises(SegmentationError, match="differs from the image shape"):
        grower.grow(seeds[:2])
    with pytest.raises(SegmentationError, match="no seeds inside the mask"):
        SeedGrower(img, method=method, mask=seeds == 0).grow(seeds)
    with pytest.raises(SegmentationError, match="NaN"):
        SeedGrower(np.full(img.shape, np.nan), method=method)


def test_a_big_volume_cross_validates_on_a_coarse_grid(monkeypatch):
    """Over CV_MAX_VOXELS the folds grow on block means; the final grow is the full grid's."""
    monkeypatch.setattr(ga, "CV_MAX_VOXELS", 6 * 24 * 24 // 8)
    img, seeds = _halves(noise=2.0)
    seeds[1, 4:8, 3:7] = 3
    seeds[4, 16:20, 3:7] = 3
    grower = SeedGrower(img, method="auto")
    out = grower.grow(seeds, background=9)
    body = grower._body
    assert body._factor == (1, 2, 2)
    assert next(iter(body._coarse.values())).shape == (6, 12, 12)
    assert body.last_scores == {"adaptive": 1.0, "sobel-watershed": 1.0}
    assert np.array_equal(out, grow_from_seeds(img, seeds, background=9, method="adaptive"))


@pytest.mark.parametrize("method", ["auto", "vote", "adaptive-selftrain"])
def test_cli_and_api_take_the_choosing_methods(method, tmp_path, capsys):
    """``auto`` and ``vote`` (methods built of other methods) through ``tagcast.grow`` and
    ``tagcast grow --method``: the same labels as ``grow_from_seeds``; bad seeds one line, exit 2."""
    import nibabel as nib
    import tagcast
    from tagcast.cli.main import main

    img, seeds = _halves()
    want = grow_from_seeds(img, seeds, background=9, method=method)
    assert np.array_equal(tagcast.grow(img, seeds, background=9, method=method), want)
    paths = {}
    for name, data in (("img", img.transpose(2, 1, 0)), ("seeds", seeds.transpose(2, 1, 0)),
                       ("empty", np.zeros(seeds.shape[::-1], np.int16))):
        paths[name] = str(tmp_path / f"{name}.nii.gz")
        nib.save(nib.Nifti1Image(np.ascontiguousarray(data), np.eye(4)), paths[name])
    out = tmp_path / "out.nii.gz"
    assert main(["grow", paths["img"], "--seeds", paths["seeds"], "-o", str(out),
                 "--background", "9", "--method", method]) == 0
    got = np.asarray(nib.load(str(out)).dataobj).transpose(2, 1, 0)
    assert np.array_equal(got, want) and set(np.unique(got).tolist()) == {0, 3}
    capsys.readouterr()
    bad = tmp_path / "bad.nii.gz"
    assert main(["grow", paths["img"], "--seeds", paths["empty"], "-o", str(bad),
                 "--method", method]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tagcast: error:") and len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err and not bad.exists()
