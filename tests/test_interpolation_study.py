"""The interpolation-study script runs on a tiny input and prints what it promises."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from evaluation import interpolation_study as S
import pytest
from tests.waiting import HANG_S

pytestmark = pytest.mark.slow  # CI's lower-bound step runs the fast tests only

REPO = Path(__file__).resolve().parents[1]


def test_quick_json_has_every_rule_and_cell_class(capsys):
    assert S.main(["--quick", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["shape"] == [24, 24, 24]
    assert {r["n"] for r in out["rows"]} == {1000, 20000}
    assert {r["cell_class"] for r in out["rows"]} == set(S.CLASSES)
    for row in out["rows"]:
        assert set(row["error"]) == set(S.STUDY_RULES)
        for rate in row["error"].values():
            assert rate is None or 0.0 <= rate <= 1.0
    totals = {r["n"]: r["count"] for r in out["rows"] if r["cell_class"] == "all"}
    parts = {}
    for r in out["rows"]:
        if r["cell_class"] != "all":
            parts[r["n"]] = parts.get(r["n"], 0) + r["count"]
    assert parts == totals == {1000: 1000, 20000: 20000}


def test_table_from_the_command_line():
    proc = subprocess.run([sys.executable, "-m", "evaluation.interpolation_study", "--quick"],
                          cwd=REPO, capture_output=True, text=True, timeout=HANG_S)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert "membership" in lines[1] and "nearest" in lines[1]
    assert sum(1 for ln in lines if ln.strip().startswith("20000")) == 4


def test_figure_is_written_or_skipped_with_a_message(tmp_path, capsys):
    target = tmp_path / "fig.png"
    assert S.main(["--quick", "--figure", str(target)]) == 0
    out = capsys.readouterr().out
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        assert "figure skipped: matplotlib is not installed" in out
        assert not target.exists()
    else:
        assert target.stat().st_size > 1000


def test_bad_points_exit_2(capsys):
    assert S.main(["--points", "many"]) == 2
    assert "--points must be numbers" in capsys.readouterr().err
