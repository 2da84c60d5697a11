"""`tagcast info` on a big file: header facts exact, value range and label counts from a sample."""

from __future__ import annotations

import json

import nibabel as nib
import numpy as np

from tagcast.cli.commands import info
from tagcast.cli.main import main


def _labels_file(tmp_path):
    lab = np.zeros((40, 30, 64), np.uint8)
    lab[5:35, 5:25, :] = 1
    lab[10:20, 10:20, 10:50] = 2
    lab[0, 0, 63] = 9                       # one voxel on a slice the sample skips
    img = nib.Nifti1Image(lab, np.diag([0.5, 0.5, 2.0, 1.0]))
    img.set_sform(img.affine, code=1)
    path = tmp_path / "big_seg.nii"
    nib.save(img, str(path))
    return path, lab


def _report(capsys, *args):
    assert main(["info", *map(str, args), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_big_file_is_described_from_a_sample_and_says_so(tmp_path, capsys, monkeypatch):
    path, lab = _labels_file(tmp_path)
    monkeypatch.setattr(info, "SAMPLE_ABOVE", 10_000)
    monkeypatch.setattr(info, "SAMPLE_VOXELS", 10_000)
    est = _report(capsys, path)
    assert est["shape"] == [40, 30, 64] and est["spacing"] == [0.5, 0.5, 2.0]
    assert est["statistics"].startswith("estimated from 1 slice in 8 along axis z")
    assert est["kind"] == "labels"
    assert "9" not in est["labels"]                       # a sample can miss a value …
    assert abs(est["labels"]["1"] - int((lab == 1).sum())) < 0.05 * (lab == 1).sum()
    exact = _report(capsys, path, "--exact")
    assert exact["statistics"] == "exact"
    assert exact["labels"] == {v: int((lab == int(v)).sum()) for v in ("1", "2", "9")}
    assert exact["max"] == 9


def test_small_file_statistics_are_exact(tmp_path, capsys):
    path, lab = _labels_file(tmp_path)
    rep = _report(capsys, path)
    assert rep["statistics"] == "exact" and rep["labels"]["9"] == 1
