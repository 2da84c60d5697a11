"""The fifth held-out group of the correction benchmark: ``--cases tuning-4`` is every case seen
before it (tuning-3's 19 and the fourth group's 4), the set candidates are chosen on.

No grow method runs on any case here."""

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from benchmarks import interactive_bench as ib  # noqa: E402
from benchmarks import real_scans  # noqa: E402
from tests.segmentation.test_real_scans_second_group import loads_asked  # noqa: E402


def test_tuning_4_is_every_case_seen_before_the_fifth_group():
    seen = ib.case_names(["tuning-4"])
    assert seen == ib.case_names(["tuning-3"]) + list(real_scans.HELD_OUT_4)
    assert len(seen) == len(set(seen)) == 23
    assert "tuning-4" in ib.GROUPS


def test_tuning_4_loads_every_earlier_real_case(monkeypatch):
    asked = loads_asked(monkeypatch)
    names = ib.case_names(["tuning-4"])
    ib.cases(False, names)
    ib.second_held_out_cases(names=names)
    ib.third_held_out_cases(names=names)
    ib.fourth_held_out_cases(names=names)
    assert asked == list(ib.TUNING_REAL + ib.HELD_OUT_REAL + real_scans.HELD_OUT_2
                         + real_scans.HELD_OUT_3 + real_scans.HELD_OUT_4)
