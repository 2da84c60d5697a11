"""benchmarks/label_files_bench.py runs (``--quick``) and prints its table: it must not rot."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from tests.waiting import HANG_S

pytestmark = pytest.mark.slow  # runs a benchmark script (CI's lower-bound step leaves it out)

REPO = Path(__file__).resolve().parents[2]


def test_label_files_bench_quick(tmp_path):
    out = subprocess.run([sys.executable, str(REPO / "benchmarks" / "label_files_bench.py"),
                          "--quick", "--json", str(tmp_path / "out.json")],
                         capture_output=True, text=True, timeout=HANG_S, cwd=REPO)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "| MetaImage read, zlib |" in out.stdout and "| .seg.nrrd read (vs slicerio) |" in out.stdout
    rows = json.loads((tmp_path / "out.json").read_text())["rows"]
    assert len(rows) == 7 and all(r["tagcast"]["wall_s"] > 0 for r in rows)
