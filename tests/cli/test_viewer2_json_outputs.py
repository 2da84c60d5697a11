"""`segment --report` and `view --stats` write JSON: a name that does not end in .json (x.qqq,
x.csv, x.txt) is refused in one line, exit 2, before any work — no labels written, no window
drawn, nothing left under the bad name.  Before, both wrote JSON bytes under any name (note10)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from tagcast.cli.main import main


def _nifti(path, data):
    import nibabel as nib

    nib.save(nib.Nifti1Image(data, np.eye(4)), str(path))
    return str(path)


@pytest.fixture
def scan(tmp_path):
    rng = np.random.default_rng(1)
    img = (rng.normal(size=(16, 16, 8)) * 50).astype(np.int16)
    img[4:10, 4:10, 2:6] += 400
    return _nifti(tmp_path / "img.nii.gz", img)


def _one_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


@pytest.mark.parametrize("name", ["x.qqq", "x.csv", "report.json.txt", "noext"])
@pytest.mark.parametrize("engine", ["memory", "dask"])
def test_segment_report_not_named_json_is_refused_before_segmenting(tmp_path, scan, capsys, name,
                                                                      engine):
    out, rep = tmp_path / "s.nii.gz", tmp_path / name
    argv = ["segment", scan, "-o", str(out), "--k", "3", "--report", str(rep)]
    if engine == "dask":
        argv += ["--engine", "dask"]
    assert main(argv) == 2
    assert _one_line(capsys) == (f"tagcast: error: {rep}: --report writes JSON; give a name "
                                 "ending in .json")
    assert not out.exists() and not rep.exists()      # refused before the work, not after


def test_segment_report_named_json_is_written(tmp_path, scan, capsys):
    out, rep = tmp_path / "s.nii.gz", tmp_path / "R.JSON"     # the case of the extension is free
    assert main(["segment", scan, "-o", str(out), "--k", "3", "--report", str(rep)]) == 0
    assert out.exists()
    assert isinstance(json.loads(rep.read_text()), dict)


@pytest.mark.parametrize("name", ["x.qqq", "x.csv", "stats.png"])
def test_view_stats_not_named_json_is_refused_before_a_frame(tmp_path, capsys, name):
    stats, shot = tmp_path / name, tmp_path / "shot.png"
    assert main(["view", "--demo", "--frames", "1", "--screenshot", str(shot),
                 "--stats", str(stats)]) == 2
    assert _one_line(capsys) == (f"tagcast: error: {stats}: --stats writes JSON; give a name "
                                 "ending in .json")
    assert not stats.exists() and not shot.exists()     # no frame was drawn


def test_view_stats_named_json_is_written(tmp_path, capsys):
    stats = tmp_path / "frames.json"
    assert main(["view", "--demo", "--demo-size", "16", "--size", "320x240", "--frames", "1",
                 "--stats", str(stats)]) == 0
    assert json.loads(stats.read_text())["frames"] == 1
