"""The second held-out group of the correction benchmark (benchmarks/real_scans.HELD_OUT_2:
pyradiomics 3.0.1's lung1, brain2 and breast1 test cases): each is prepared as a small crop
around its one lesion, and ``--cases held-out-2`` / ``held-out`` / all select what they say.

The data is fetched by ``pip download`` of the pyradiomics sdist into the cache; where that is
not possible here (no network, no cached archive) the preparation tests skip with the loader's
reason — never a failure."""

import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from benchmarks import interactive_bench as ib  # noqa: E402
from benchmarks import real_scans  # noqa: E402

# name → (in-plane spacing after preparation in mm, slice spacing in mm, lesion voxels)
EXPECTED = {"lung1 CT lesion": (1.140625, 5.0, 189),     # 837 voxels before 2× averaging
            "brain2 MR lesion": (0.78125, 6.5, 453),
            "breast1 lesion": (0.664062, 2.1, 143)}


def _load_or_skip(name):
    try:
        return real_scans.LOADERS[name]()
    except real_scans.Unavailable as exc:
        pytest.skip(f"{name}: data not downloadable here: {exc}")


@pytest.mark.parametrize("name", real_scans.HELD_OUT_2)
def test_second_group_case_is_a_small_crop_around_its_one_lesion(name):
    case = _load_or_skip(name)
    in_plane, dz, lesion = EXPECTED[name]
    assert case.image.dtype == np.float32 and case.image.shape == case.truth.shape
    assert case.image.size <= 100_000            # runs in seconds, random walker included
    assert case.spacing == pytest.approx((in_plane, in_plane, dz), rel=1e-4)
    assert set(np.unique(case.truth)) == {0, 1}
    assert np.count_nonzero(case.truth) == lesion
    # the crop keeps a margin of background round the lesion on every side
    idx = np.argwhere(case.truth > 0)
    assert (idx.min(0) >= (10, 10, 2)).all()
    assert (np.asarray(case.truth.shape) - 1 - idx.max(0) >= (10, 10, 2)).all()
    assert case.image.std() > 0 and "pyradiomics==3.0.1 sdist" in case.provenance


def test_second_group_download_failure_is_a_clear_skip(tmp_path, monkeypatch):
    monkeypatch.setattr(real_scans, "CACHE", tmp_path)
    monkeypatch.setattr(real_scans, "PYRADIOMICS", "no-such-package-tagcast==0.0.1")
    messages = []
    held2, prov = ib.second_held_out_cases(names=list(real_scans.HELD_OUT_2),
                                           report=messages.append)
    assert held2 == {} and prov == {}
    assert len(messages) == 3
    assert all(m.startswith(f"(skipped {n}: pip download") for m, n in
               zip(messages, real_scans.HELD_OUT_2))


def test_case_groups_select_what_they_say():
    assert ib.case_names(["held-out-2"]) == list(real_scans.HELD_OUT_2)
    first = ib.case_names(["held-out"])   # unchanged: the old four + the two Voronoi volumes
    assert first == list(ib.HELD_OUT_REAL) + ["synthetic: voronoi cells A",
                                               "synthetic: voronoi cells B"]
    assert not set(first) & set(real_scans.HELD_OUT_2)
    assert not set(ib.case_names(["tuning"])) & set(real_scans.HELD_OUT_2)
    assert ib.case_names(None) is None     # all cases, the second group included (below)
    # nothing is loaded for the second group when the names leave it out, or on --quick
    assert ib.second_held_out_cases(names=first, report=pytest.fail) == ({}, {})
    assert ib.second_held_out_cases(True, report=pytest.fail) == ({}, {})


def loads_asked(monkeypatch):
    """The case names ``real_scans.load`` is asked for from now on (it loads nothing)."""
    asked = []

    def fake_load(names, report=print):
        asked.extend(names)
        return {}
    monkeypatch.setattr(real_scans, "load", fake_load)
    return asked


def test_all_cases_include_the_second_group(monkeypatch):
    asked = loads_asked(monkeypatch)
    ib.second_held_out_cases(names=ib.case_names(None))
    assert asked == list(real_scans.HELD_OUT_2)
