"""`tagcast convert`: writes an OME-Zarr that reads back the same; checks OUT first; atomic."""

from __future__ import annotations

import nibabel as nib
import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.cli.main import main  # noqa: E402
from tagcast.io import load_labels, load_volume  # noqa: E402


@pytest.fixture
def nifti_pair(tmp_path):
    rng = np.random.default_rng(2)
    data = rng.integers(-500, 500, size=(30, 26, 18)).astype(np.int16)
    lab = np.zeros(data.shape, np.uint8)
    lab[3:12, 4:20, 2:10] = 2
    lab[15:25, 10:12, 5:15] = 5
    aff = np.diag([-0.9, -0.9, 2.5, 1.0])         # LPS on disk: stored flipped
    aff[:3, 3] = [12.0, 8.0, -40.0]
    for name, arr in (("ct.nii", data), ("seg.nii", lab)):
        img = nib.Nifti1Image(arr, aff)
        img.set_sform(aff, code=1)
        img.set_qform(aff, code=1)
        nib.save(img, str(tmp_path / name))
    return tmp_path / "ct.nii", tmp_path / "seg.nii"


def test_convert_round_trip(nifti_pair, tmp_path, capsys):
    ct, seg = nifti_pair
    out = tmp_path / "out.ome.zarr"
    assert main(["convert", str(ct), "--labels", str(seg), "-o", str(out), "--chunks", "16",
                 "--levels", "2"]) == 0
    stdout = capsys.readouterr().out
    assert "2 levels (30×26×18, 15×13×9)" in stdout and "2 label values" in stdout
    ref, ref_lab = load_volume(ct), load_labels(seg)
    back = load_volume(out)
    assert np.array_equal(back.data, ref.data)
    assert np.allclose(back.affine, ref.affine)
    lab = load_labels(out / "labels" / "labels", like=back)
    assert np.array_equal(lab.original(), ref_lab.original())
    # the image's own labels are found when --labels is not given
    out2 = tmp_path / "again.ome.zarr"
    assert main(["convert", str(out), "-o", str(out2), "--chunks", "16"]) == 0
    assert np.array_equal(load_labels(out2 / "labels" / "labels").original(), ref_lab.original())


def test_convert_checks_the_output_first_and_leaves_nothing_half_written(nifti_pair, tmp_path, capsys):
    ct, seg = nifti_pair
    assert main(["convert", str(ct), "-o", str(tmp_path / "x.nii")]) == 2
    assert "must be a .ome.zarr" in capsys.readouterr().err
    out = tmp_path / "o.ome.zarr"
    out.mkdir()
    assert main(["convert", str(ct), "-o", str(out)]) == 2
    assert "exists; pass --force" in capsys.readouterr().err
    assert main(["convert", str(ct), "-o", str(tmp_path / "nope" / "o.ome.zarr")]) == 2
    assert "does not exist" in capsys.readouterr().err
    bad = tmp_path / "bad.nii"
    bad.write_bytes(b"not a nifti at all" * 30)
    assert main(["convert", str(bad), "-o", str(tmp_path / "b.ome.zarr")]) == 2
    assert not (tmp_path / "b.ome.zarr").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary, no claim
    assert main(["convert", str(ct), "--labels", str(seg), "-o", str(out), "--force", "--chunks", "16"]) == 0
    assert load_volume(out).data.shape == (30, 26, 18)


def test_render_an_ome_zarr_within_a_budget_says_so(nifti_pair, tmp_path, capsys):
    import json

    ct, seg = nifti_pair
    out = tmp_path / "r.ome.zarr"
    assert main(["convert", str(ct), "--labels", str(seg), "-o", str(out), "--chunks", "16",
                 "--levels", "2"]) == 0
    capsys.readouterr()
    assert main(["render", str(out), "--gpu-budget", "0.03", "--bench", "1", "--size", "32x32"]) == 0
    res = capture = capsys.readouterr()
    report = json.loads(res.out)
    assert report["level"] == 1 and report["level_shape"] == [15, 13, 9]
    assert report["texture_mb"] <= report["gpu_budget_mb"]
    assert "using the image's labels" in capture.err and "rendered pyramid level 1" in capture.err


def test_interrupted_convert_leaves_no_output(nifti_pair, tmp_path, capsys, monkeypatch):
    import ome_zarr.writer as writer    # write_ome_zarr imports it at call time: patch it there

    ct, seg = nifti_pair

    def interrupted(*a, **kw):            # the image is written, then Ctrl-C during the labels
        raise KeyboardInterrupt

    monkeypatch.setattr(writer, "write_multiscale_labels", interrupted)
    out = tmp_path / "c.ome.zarr"
    assert main(["convert", str(ct), "--labels", str(seg), "-o", str(out), "--chunks", "16"]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
