"""`tagcast segment` on a small NIfTI, a 2D PNG, with --mask/--params/--report, and bad input."""

import json

import numpy as np
import pytest

from tagcast.cli.main import main


def _nifti(path, data, spacing=(2.0, 2.0, 2.0)):
    import nibabel as nib
    nib.save(nib.Nifti1Image(data, np.diag(list(spacing) + [1.0])), str(path))
    return path


def _volume():
    vol = np.zeros((24, 24, 24), np.int16)
    vol[4:12, 4:12, 4:12] = 300
    vol[14:22, 14:22, 14:22] = 800
    return vol + np.random.default_rng(0).integers(-20, 20, vol.shape).astype(np.int16)


def test_nifti_in_labels_out_and_report(tmp_path, capsys):
    import nibabel as nib
    src = _nifti(tmp_path / "vol.nii.gz", _volume())
    out, rep = tmp_path / "seg.nii.gz", tmp_path / "rep.json"
    assert main(["segment", str(src), "-o", str(out), "--k", "3", "--report", str(rep)]) == 0
    lab = np.asarray(nib.load(str(out)).dataobj)
    assert lab.shape == (24, 24, 24) and set(np.unique(lab).tolist()) == {0, 1, 2}
    assert lab[8, 8, 8] != lab[18, 18, 18] and lab[0, 0, 0] == 0
    report = json.loads(rep.read_text())
    assert report["report"]["n_objects"] == 2 and len(report["objects"]) == 2
    assert report["objects"][0]["volume_ml"] == pytest.approx(report["objects"][0]["voxel_count"] * 8 / 1000)
    captured = capsys.readouterr()
    assert "2 objects" in captured.out and "kmeans" in captured.err


def test_existing_output_kept_unless_force(tmp_path, capsys):
    src = _nifti(tmp_path / "vol.nii.gz", _volume())
    out = tmp_path / "seg.nii.gz"
    out.write_bytes(b"keep me")
    assert main(["segment", str(src), "-o", str(out)]) == 2
    assert out.read_bytes() == b"keep me"
    assert "already exists" in capsys.readouterr().err
    assert main(["segment", str(src), "-o", str(out), "--force"]) == 0
    assert out.read_bytes() != b"keep me"


def test_png_gives_label_png_and_overlay(tmp_path):
    from PIL import Image

    img = np.full((48, 64, 3), 20, np.uint8)
    img[8:24, 8:24] = (220, 40, 40)
    img[28:44, 36:60] = (40, 220, 40)
    Image.fromarray(img).save(tmp_path / "photo.png")
    out = tmp_path / "labels.png"
    assert main(["segment", str(tmp_path / "photo.png"), "-o", str(out), "--k", "3"]) == 0
    lab = np.array(Image.open(out))
    assert lab.shape == (48, 64) and lab[0, 0] == 0
    assert lab[15, 15] > 0 and lab[35, 45] > 0 and lab[15, 15] != lab[35, 45]
    ov = np.array(Image.open(tmp_path / "labels_overlay.png"))
    assert ov.shape == (48, 64, 3)
    assert not np.array_equal(ov[15, 15], img[15, 15])   # coloured where there is an object
    assert np.array_equal(ov[0, 0], ov[1, 1])            # background left as image grey


def test_mask_and_params(tmp_path):
    import nibabel as nib
    vol = _volume()
    src = _nifti(tmp_path / "vol.nii.gz", vol)
    m = np.zeros(vol.shape, np.uint8)
    m[12:, 12:, 12:] = 1
    mask = _nifti(tmp_path / "mask.nii.gz", m)
    params = tmp_path / "p.json"
    params.write_text(json.dumps({"vote_iterations": 1, "epsilon_mm": None}))
    out = tmp_path / "seg.nii.gz"
    assert main(["segment", str(src), "-o", str(out), "--k", "2", "--mask", str(mask),
                 "--params", str(params)]) == 0
    lab = np.asarray(nib.load(str(out)).dataobj)
    assert not lab[m == 0].any() and lab[18, 18, 18] > 0


def test_bad_params_and_bad_k(tmp_path, capsys):
    src = _nifti(tmp_path / "vol.nii.gz", _volume())
    params = tmp_path / "p.json"
    params.write_text('{"kmeans_round": 2}')
    assert main(["segment", str(src), "-o", str(tmp_path / "o.nii.gz"), "--params", str(params)]) == 2
    err = capsys.readouterr().err
    assert "p.json" in err and "kmeans_round" in err and "Traceback" not in err
    assert main(["segment", str(src), "-o", str(tmp_path / "o.nii.gz"), "--k", "1"]) == 2
    assert not (tmp_path / "o.nii.gz").exists()


def test_constant_volume_is_a_clean_error(tmp_path, capsys):
    src = _nifti(tmp_path / "flat.nii.gz", np.full((8, 8, 8), 5, np.int16))
    out = tmp_path / "o.nii.gz"
    assert main(["segment", str(src), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "flat.nii.gz" in err and "constant" in err
    assert not out.exists()


def test_shared_ct(totalseg_dir, tmp_path):
    import nibabel as nib
    out = tmp_path / "ct_seg.nii.gz"
    assert main(["segment", str(totalseg_dir / "example_ct_sm.nii.gz"), "-o", str(out)]) == 0
    img = nib.load(str(out))
    assert img.shape == (122, 101, 30)
    np.testing.assert_allclose(img.affine, nib.load(str(totalseg_dir / "example_ct_sm.nii.gz")).affine)
    assert len(np.unique(np.asarray(img.dataobj))) >= 4


def test_existing_report_refused_before_any_output(tmp_path, capsys):
    src = _nifti(tmp_path / "vol.nii.gz", _volume())
    rep = tmp_path / "rep.json"
    rep.write_text("{}")
    out = tmp_path / "seg.nii.gz"
    assert main(["segment", str(src), "-o", str(out), "--report", str(rep)]) == 2
    assert "rep.json" in capsys.readouterr().err
    assert not out.exists() and rep.read_text() == "{}"


def test_mask_folder_output_has_one_mask_per_object_and_reads_back(tmp_path, capsys):
    from tagcast.io import load_labels, load_volume

    src = _nifti(tmp_path / "vol.nii.gz", _volume())
    ref = tmp_path / "seg.nii.gz"
    assert main(["segment", str(src), "-o", str(ref), "--k", "3"]) == 0
    out = tmp_path / "masks"
    assert main(["segment", str(src), "-o", str(out) + "/", "--k", "3"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["label_1.nii.gz", "label_2.nii.gz"]
    back = load_labels(out, like=load_volume(src))
    import nibabel as nib
    np.testing.assert_array_equal(back.original(), np.asarray(nib.load(str(ref)).dataobj))


def test_a_report_inside_the_mask_folder_is_refused_before_work(tmp_path, capsys):
    src = _nifti(tmp_path / "vol.nii.gz", _volume())
    out = tmp_path / "masks"
    assert main(["segment", str(src), "-o", str(out) + "/", "--report", str(out / "r.json")]) == 2
    assert "inside the mask folder" in capsys.readouterr().err and not out.exists()


def test_modality_flag_reaches_the_report(tmp_path):
    """--modality and --spatial-prior override the defaults; the report says which ran."""
    import json as _json

    import numpy as _np

    from tagcast.cli.main import main as _main

    vol = _np.full((24, 24, 24), -1000.0, _np.float32)
    vol[4:20, 4:20, 4:20] = 40.0
    vol[8:12, 8:12, 8:12] = 400.0
    src = tmp_path / "ct.npy"
    _np.save(src, vol)
    rep = tmp_path / "r.json"
    assert _main(["segment", str(src), "-o", str(tmp_path / "a.nii.gz"), "--k", "3",
                  "--report", str(rep)]) == 0
    d = _json.loads(rep.read_text())
    assert d["report"]["modality"] == "ct" and d["params"]["centre_init"] == "hu"
    assert _main(["segment", str(src), "-o", str(tmp_path / "b.nii.gz"), "--k", "3",
                  "--modality", "generic", "--spatial-prior", "mrf", "--report",
                  str(tmp_path / "r2.json")]) == 0
    d = _json.loads((tmp_path / "r2.json").read_text())
    assert d["report"]["modality"] == "generic" and d["params"]["spatial_prior"] == "mrf"
    assert d["params"]["necks"] is False
