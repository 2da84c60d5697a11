"""The renderer benchmark's smoke run (--quick) works and prints its table."""

from benchmarks import render_bench


def test_quick_bench_prints_the_table(capsys, gl_ctx, tmp_path, monkeypatch):
    monkeypatch.setenv("TAGCAST_CACHE_DIR", str(tmp_path / "cache"))
    out = tmp_path / "bench.json"
    assert render_bench.main(["--quick", "--no-vispy", "--size", "32", "--pixels", "48", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    for row in ("| baseline |", "| nearest+skip |", "| snap+skip |", "| membership+skip |", "nearest+skip / baseline"):
        assert row in text
    import json

    res = json.loads(out.read_text())["results"]
    assert res["nearest+skip"]["samples"] <= res["nearest"]["samples"]
    assert res["snap"]["in_objects"] > 0 and res["baseline"]["cpu_ms"] > 0
