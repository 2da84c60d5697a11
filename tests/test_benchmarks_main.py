"""``python3 -m benchmarks`` and ``python3 -m evaluation``: the list of scripts, running one by
name, and the README tables that must name every script with its exact command."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from benchmarks.__main__ import scripts  # noqa: E402
from tests.waiting import HANG_S


EVALUATION = REPO / "evaluation"


def _run(*args, timeout=HANG_S, package="benchmarks"):
    return subprocess.run([sys.executable, "-m", package, *args], cwd=REPO,
                          capture_output=True, text=True, timeout=timeout)


def test_list_names_every_script_once_with_its_docstring_line():
    out = _run()
    assert out.returncode == 0, out.stderr
    lines = [ln.split() for ln in out.stdout.splitlines() if ln.startswith("  ")]
    names = [ln[0] for ln in lines]
    assert names == list(scripts()) and len(set(names)) == len(names)
    assert {"segment_bench", "segment_quality", "render_bench"} <= set(names)
    assert not [n for n in names if n.startswith("eval")]        # figures are evaluation's
    bench = next(" ".join(ln[1:]) for ln in lines if ln[0] == "segment_bench")
    assert bench.startswith("Speed and memory of the segmentation pipeline")
    # helpers without a __main__ block are not scripts
    assert not {"phantoms", "_metrics"} & set(names)


def test_evaluation_lists_the_figures_and_studies_and_nothing_else():
    out = _run(package="evaluation")
    assert out.returncode == 0, out.stderr
    names = [ln.split()[0] for ln in out.stdout.splitlines() if ln.startswith("  ")]
    assert names == list(scripts(EVALUATION))
    assert {"eval_report.run_all", "eval_report.build", "interpolation_study", "grow_explore",
            "eval_screenshots"} <= set(names)
    assert not {"figures", "analytic_phantom"} & set(names)          # helpers


def test_runs_one_script_with_its_arguments():
    out = _run("interpolation_study", "--quick", timeout=HANG_S, package="evaluation")
    assert out.returncode == 0, out.stderr[-2000:]
    lines = out.stdout.splitlines()  # the same table as python3 -m evaluation.interpolation_study
    assert "membership" in lines[1] and "nearest" in lines[1]
    assert sum(1 for ln in lines if ln.strip().startswith("20000")) == 4


def test_unknown_name_and_helper_are_one_line_errors():
    for name, why in (("no_such_bench", "is not a script here"),
                      ("phantoms", "is a helper module, not a script")):
        out = _run(name)
        assert out.returncode == 2 and out.stdout == ""
        assert out.stderr.strip().splitlines() == [
            f"benchmarks: error: '{name}' {why}; `python3 -m benchmarks` lists the scripts"]


def test_readme_tables_name_every_script_with_its_command():
    for package, folder in (("benchmarks", REPO / "benchmarks"), ("evaluation", EVALUATION)):
        text = (folder / "README.md").read_text(encoding="utf-8")
        rows = [ln for ln in text.splitlines() if ln.startswith("| `")]
        commands = set(re.findall(rf"`python3 -m {package}\.([a-z0-9_.]+)", "\n".join(rows)))
        missing = set(scripts(folder)) - commands
        assert not missing, f"{package}/README.md has no table row for {sorted(missing)}"
        # and no other spelling of a command anywhere in it
        assert not re.search(rf"python3? {package}/|python -m {package}", text)
