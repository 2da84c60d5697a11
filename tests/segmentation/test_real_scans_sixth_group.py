"""The sixth held-out group of the correction benchmark: ``--cases tuning-5`` is every case seen
before it (tuning-4's 23 and the fifth group's 4 lung GTV CTs, 27), the set candidates are
chosen on for JUDGE6.

No grow method runs on any case here."""

import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from benchmarks import interactive_bench as ib  # noqa: E402
from benchmarks import real_scans  # noqa: E402
from tests.segmentation.test_real_scans_second_group import loads_asked  # noqa: E402


def test_tuning_5_is_every_case_seen_before_the_sixth_group():
    seen = ib.case_names(["tuning-5"])
    assert seen == ib.case_names(["tuning-4"]) + list(real_scans.HELD_OUT_5)
    assert len(seen) == len(set(seen)) == 27
    assert "tuning-5" in ib.GROUPS


def test_tuning_5_loads_every_earlier_real_case(monkeypatch):
    asked = loads_asked(monkeypatch)
    names = ib.case_names(["tuning-5"])
    tuning, held, _ = ib.cases(True, names)     # the synthetic ones, built small
    assert len(tuning) == 4 and len(held) == 2
    ib.cases(False, names)
    for group in (ib.second_held_out_cases, ib.third_held_out_cases, ib.fourth_held_out_cases,
                  ib.fifth_held_out_cases):
        group(names=names)
    assert asked == list(ib.TUNING_REAL + ib.HELD_OUT_REAL + real_scans.HELD_OUT_2
                         + real_scans.HELD_OUT_3 + real_scans.HELD_OUT_4
                         + real_scans.HELD_OUT_5)


def test_the_cases_help_names_tuning_5(capsys):
    with pytest.raises(SystemExit):
        ib.main(["--help"])
    assert "tuning-5 (tuning-4 + held-out-5)" in " ".join(capsys.readouterr().out.split())
