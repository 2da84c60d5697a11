"""`tagcast stats`: the table on stdout and in the CSV equals numpy's figures; bad input is one
line, exit 2, and no CSV (existing file without --force, the CSV named like an input, off grid)."""

import csv
import subprocess
import sys

import numpy as np
import pytest
from tagcast.cli.main import main
from tests.waiting import HANG_S


def _nifti(path, data, spacing=(2.0, 1.5, 1.0)):
    import nibabel as nib

    nib.save(nib.Nifti1Image(data, np.diag(list(spacing) + [1.0])), str(path))
    return path


@pytest.fixture()
def scan(tmp_path):
    rng = np.random.default_rng(0)
    img = rng.normal(40, 10, (16, 18, 20)).astype(np.float32)
    lab = np.zeros(img.shape, np.int16)
    lab[2:8, 3:9, 4:10] = 3
    lab[10:14, 10:15, 5:9] = 12
    return (_nifti(tmp_path / "ct.nii.gz", img), _nifti(tmp_path / "seg.nii.gz", lab), img, lab)


def test_csv_holds_numpy_figures_and_lut_names(tmp_path, scan, capsys):
    ct, seg, img, lab = scan
    lut = tmp_path / "names.json"
    lut.write_text('{"format": "tagcast-lut", "version": 1, "objects": ['
                   '{"label": 3, "name": "liver", "rgba": [1, 0, 0, 1]}]}')
    out = tmp_path / "stats.csv"
    assert main(["stats", str(seg), "--image", str(ct), "--lut", str(lut), "--csv", str(out)]) == 0
    text = capsys.readouterr().out
    assert "liver" in text and "wrote" in text
    rows = list(csv.DictReader(out.open()))
    assert [r["value"] for r in rows] == ["3", "12"] and rows[0]["name"] == "liver"
    for r in rows:
        sel = img[lab == int(r["value"])].astype(float)
        assert int(r["voxels"]) == sel.size
        assert float(r["volume_ml"]) == pytest.approx(sel.size * 3.0 / 1000, rel=1e-5)
        assert float(r["mean"]) == pytest.approx(sel.mean(), rel=1e-5)
        assert float(r["sd"]) == pytest.approx(sel.std(), rel=1e-4)
        assert float(r["min"]) == pytest.approx(sel.min(), rel=1e-5)
        assert float(r["max"]) == pytest.approx(sel.max(), rel=1e-5)
        assert float(r["surface_mm2"]) > 0
    assert rows[1]["name"] == "label 12"          # the default name of an object the LUT does not name


def test_without_image_and_surface(scan, capsys):
    _, seg, _, lab = scan
    assert main(["stats", str(seg), "--no-surface"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:3] == ["value", "name", "voxels"]
    first = lines[1].split()
    assert first[0] == "3" and str((lab == 3).sum()) in first
    assert len(lines) == 3


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "tagcast", *map(str, args)], capture_output=True,
                          text=True, timeout=HANG_S)


def test_bad_inputs_are_one_line_exit_2_and_write_nothing(tmp_path, scan):
    ct, seg, img, lab = scan
    existing = tmp_path / "old.csv"
    existing.write_text("keep me\n")
    other = _nifti(tmp_path / "other.nii.gz", img[:-1])
    empty = _nifti(tmp_path / "empty.nii.gz", np.zeros((4, 4, 4), np.uint8))
    cases = [
        (["stats", seg, "--csv", existing], "already exists"),
        (["stats", seg, "--csv", seg, "--force"], "is the LABELS input"),
        (["stats", seg, "--csv", tmp_path / "nofolder" / "s.csv"], "does not exist"),
        (["stats", seg, "--csv", tmp_path / "s.txt"], "ending in .csv"),
        (["stats", seg, "--image", other, "--csv", tmp_path / "a.csv"], "grid"),
        (["stats", tmp_path / "missing.nii.gz"], "missing.nii.gz"),
        (["stats", empty], "no object"),
        (["stats", seg, "--lut", tmp_path / "nolut.json"], "nolut.json"),
    ]
    for args, message in cases:
        res = _cli(*args)
        assert res.returncode == 2, (args, res.stderr)
        err = res.stderr.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("tagcast: error:") and message in err[0], (args, err)
    assert existing.read_text() == "keep me\n"
    assert not (tmp_path / "a.csv").exists() and not (tmp_path / "s.txt").exists()
    res = _cli("stats", seg, "--csv", existing, "--force", "--no-surface")
    assert res.returncode == 0 and existing.read_text().startswith("value,name,voxels")


def test_2d_labels_get_area_and_perimeter(tmp_path, capsys):
    from PIL import Image

    lab = np.zeros((20, 30), np.uint8)
    lab[2:8, 3:9] = 1                                   # 6 × 6 pixels
    Image.fromarray(lab).save(tmp_path / "lab.png")
    out = tmp_path / "s.csv"
    assert main(["stats", str(tmp_path / "lab.png"), "--csv", str(out)]) == 0
    assert capsys.readouterr().out.split()[:4] == ["value", "name", "pixels", "area_mm2"]
    (row,) = list(csv.DictReader(out.open()))
    assert row["pixels"] == "36" and float(row["area_mm2"]) == pytest.approx(36.0)
    assert 20 < float(row["perimeter_mm"]) < 24        # marching squares cuts the 4 corners
