"""`tagcast render --gpu-budget`: pixel-identical when the volume fits, the coarser level when not."""

from __future__ import annotations

import json

import nibabel as nib
import numpy as np

from tagcast.cli.main import main


def _pair(tmp_path):
    x, y, z = np.mgrid[:40, :36, :30]
    lab = ((x - 20) ** 2 + (y - 18) ** 2 + (z - 15) ** 2 < 120).astype(np.uint8)
    lab[5:35, 17, 15] = 2                                  # a thin rod
    data = (lab.astype(np.int16) * 400 - 200).astype(np.int16)
    for name, arr in (("v.nii", data), ("l.nii", lab)):
        img = nib.Nifti1Image(arr, np.eye(4))
        img.set_sform(np.eye(4), code=1)
        nib.save(img, str(tmp_path / name))
    return str(tmp_path / "v.nii"), str(tmp_path / "l.nii")


def test_budget_that_fits_is_pixel_identical_and_a_small_one_is_said(tmp_path, capsys):
    v, lab = _pair(tmp_path)
    base = ["render", v, "--labels", lab, "--size", "48x48", "--force"]
    assert main(base + ["-o", str(tmp_path / "a.png")]) == 0
    assert main(base + ["-o", str(tmp_path / "b.png"), "--gpu-budget", "500"]) == 0
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    capsys.readouterr()
    assert main(base + ["-o", str(tmp_path / "c.png"), "--gpu-budget", "0.1"]) == 0
    err = capsys.readouterr().err
    assert "rendered pyramid level 1 (20×18×15)" in err
    assert (tmp_path / "c.png").read_bytes() != (tmp_path / "a.png").read_bytes()
    assert main(base + ["--bench", "1", "--gpu-budget", "0.1"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["level"] == 1 and report["full_shape"] == [40, 36, 30]
    assert main(base + ["--bench", "1"]) == 0
    assert json.loads(capsys.readouterr().out)["level"] == 0
