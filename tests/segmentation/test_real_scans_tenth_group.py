"""The tenth held-out group of the correction benchmark (benchmarks/interactive_bench.HELD_OUT_10,
built by benchmarks/tenth_scans.py): three **synthetic** volumes of branching tubular trees from
the third generator, benchmarks/vessel_phantom.py (no new real labelled volume was found in the
registries).  Each case is the recipe's, the same arrays every time; ``--cases held-out-10``
selects it, the default all includes it since its one judging run (until then it ran by name
only), and ``--cases tuning-10``
is tuning-9's 39 cases and the group's 3.

No grow method runs on any case here."""

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage as ndi

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from benchmarks import grow_cases as gc  # noqa: E402
from benchmarks import interactive_bench as ib  # noqa: E402
from benchmarks import real_scans, tenth_scans, vessel_phantom as vp  # noqa: E402

# name → (shape, spacing, {tree: voxels}) as the recipe draws them (seeded)
EXPECTED = {
    "synthetic vessel trees CT": ((96, 96, 40), (0.8, 0.8, 1.5), {1: 1491, 2: 1460, 3: 1645}),
    "synthetic vessel trees MR": ((80, 80, 56), (1.0, 1.0, 1.0),
                                  {1: 1704, 2: 1783, 3: 1514, 4: 1356}),
    "synthetic neurites": ((96, 96, 36), (1.0, 1.0, 1.0), {1: 1052, 2: 442, 3: 1539, 4: 760}),
}


@pytest.fixture(scope="module")
def cases():
    return {name: load() for name, load in tenth_scans.LOADERS.items()}


@pytest.mark.parametrize("name", list(EXPECTED))
def test_tenth_group_case_is_its_recipe(cases, name):
    case = cases[name]
    shape, spacing, sizes = EXPECTED[name]
    assert case.image.shape == case.truth.shape == shape and case.spacing == spacing
    assert case.image.dtype == np.float32 and np.isfinite(case.image).all()
    ids, counts = np.unique(case.truth[case.truth > 0], return_counts=True)
    assert dict(zip(ids.tolist(), counts.tolist())) == sizes
    assert case.image.size <= 400_000              # the random walker runs on every one
    assert case.provenance.startswith("SYNTHETIC (benchmarks/vessel_phantom.py")
    # the protocol's first seeds reach every object and leave background dots
    seeds = gc.draw_seeds(case.truth, occupied=case.occupied)
    assert set(np.unique(seeds)) == set(sizes) | {0, gc.BACKGROUND}
    assert np.count_nonzero(seeds == gc.BACKGROUND) > 100


def test_the_same_arguments_give_the_same_arrays():
    a = vp.make_trees(vp.CASES["synthetic neurites"])
    b = vp.make_trees(vp.CASES["synthetic neurites"])
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    other = vp.make_trees(replace(vp.CASES["synthetic neurites"], seed=304))
    assert not np.array_equal(a[1], other[1])


@pytest.mark.parametrize("name", list(EXPECTED))
def test_the_objects_are_thin_branching_tubes(cases, name):
    truth = cases[name].truth
    for obj in EXPECTED[name][2]:
        m = truth == obj
        depth = ndi.distance_transform_edt(m)
        # tubes: no voxel deeper than a few voxels (the somata are the neurites' deepest)
        assert depth.max() <= (5.5 if name == "synthetic neurites" else 4.5)
        # long: the object spans far more than its thickness along its longest axis
        span = max(np.ptp(ax) for ax in np.nonzero(m)) + 1
        assert span >= 8 * depth.max()
        # branching, not a slab or a cell: it fills under 3 % of its bounding box (the Voronoi
        # cells fill 3.4-37 %, the lesion, nuclei and MR tissues 39-55 %)
        box = tuple(slice(a.min(), a.max() + 1) for a in np.nonzero(m))
        assert m[box].mean() < 0.03


def test_the_ct_duct_tree_is_dark_and_the_vessels_bright(cases):
    case = cases["synthetic vessel trees CT"]
    host = ndi.binary_erosion(case.image > 0.25, iterations=2) & (case.truth == 0)
    parenchyma = np.median(case.image[host])
    core = [ndi.binary_erosion(case.truth == t) for t in (1, 2, 3)]
    assert np.median(case.image[core[0]]) > parenchyma + 0.2          # bright (arterial)
    assert np.median(case.image[core[1]]) > parenchyma + 0.1          # bright (portal)
    assert np.median(case.image[core[2]]) < parenchyma - 0.1          # dark (duct)


def test_an_unlabelled_distractor_tree_is_drawn_but_not_an_object():
    s = vp.CASES["synthetic vessel trees CT"]
    *_, info = vp.make_trees(s)
    assert s.distractors == 1 and len(info["fine_voxels"]) == s.trees + s.distractors
    assert info["fine_voxels"][-1] > 1000                              # drawn ...
    truth = vp.make_trees(s)[1]
    assert truth.max() == s.trees                                      # ... and not labelled


def test_held_out_10_is_its_group_and_in_the_default_all_since_its_judging_run():
    group = list(ib.HELD_OUT_10)
    assert group == list(EXPECTED) and ib.case_names(["held-out-10"]) == group
    assert {"held-out-10", "tuning-10"} <= set(ib.GROUPS)
    every, _ = ib.tenth_held_out_cases(names=ib.case_names(None))            # the default all
    assert list(every) == group
    assert ib.tenth_held_out_cases(names=ib.case_names(["tuning-9"])) == ({}, {})
    assert ib.tenth_held_out_cases(True, names=group) == ({}, {})            # --quick
    held, prov = ib.tenth_held_out_cases(names=["synthetic neurites"])
    assert list(held) == ["synthetic neurites"] and len(held["synthetic neurites"]) == 4
    assert prov["synthetic neurites"].startswith("SYNTHETIC")
    for other in (real_scans.HELD_OUT_2, real_scans.HELD_OUT_3, real_scans.HELD_OUT_4,
                  real_scans.HELD_OUT_5, real_scans.HELD_OUT_6, real_scans.HELD_OUT_7,
                  real_scans.HELD_OUT_8, real_scans.HELD_OUT_9, ib.case_names(["tuning-9"])):
        assert not set(group) & set(other)
    assert not set(group) & set(real_scans.LOADERS)          # not a real scan anywhere


def test_tuning_10_is_tuning_9_and_the_tenth_group(monkeypatch, capsys):
    seen = ib.case_names(["tuning-10"])
    assert seen == ib.case_names(["tuning-9"]) + list(ib.HELD_OUT_10)
    assert len(seen) == len(set(seen)) == 42
    monkeypatch.setenv("COLUMNS", "500")     # argparse wraps the help at hyphens otherwise
    with pytest.raises(SystemExit):
        ib.main(["--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "held-out-10 (the tenth, synthetic)" in out
    assert "tuning-10 (tuning-9 + held-out-10)" in out
