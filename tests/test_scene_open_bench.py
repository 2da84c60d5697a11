"""benchmarks/scene_open_bench.py --quick: a generated CT scene opened with and without its
segmentation in child processes; both rows printed with their stages, the objects and seeds
shown, and the save row."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")


@pytest.mark.slow
def test_the_quick_run_prints_both_opens_and_the_save(tmp_path):
    out = tmp_path / "runs.json"
    repo = Path(__file__).resolve().parents[1]
    r = subprocess.run([sys.executable, "-m", "benchmarks.scene_open_bench", "--quick", "--json",
                        str(out)], cwd=repo, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "open noseg: first picture" in r.stdout and "open seg: first picture" in r.stdout
    (run,) = json.loads(out.read_text())
    assert run["noseg"]["objects"] == 0 and run["seg"]["objects"] == 4
    assert run["seg"]["seed_voxels"] == 0            # the seeds come with level 0 (refinement)
    stages = run["seg"]["stages"]
    assert stages["  decompression (streamed read)"]["calls"] == 1
    assert stages["  decompression (pynrrd nrrd.read)"]["calls"] == 0
    assert run["save"]["label_map_mb"] >= 0 and "summary" in r.stdout
