"""The label-tools benchmark runs on a tiny volume (so it cannot rot) and prints every row."""

from benchmarks.label_tools_bench import main


def test_label_tools_bench_runs(capsys):
    assert main(["--sizes", "24"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:3] == ["size", "tool", "CPU"]
    rows = [ln for ln in lines[1:] if ln.strip().startswith("24³")]
    assert len(rows) == 7 and any("margin" in r for r in rows) and any("stats" in r for r in rows)
