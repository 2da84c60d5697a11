"""`tagcast info`: agrees with nibabel on the real scans; label tables; JSON; warnings; --demo."""

from __future__ import annotations

import json

import nibabel as nib
import numpy as np
import pytest

from tagcast.cli.main import main
from tagcast.errors import TagcastError
from tagcast.io import check_gl_texture_size
from tests.io.test_io_samples import coronal_geometry, write_dicom_series


def _info_json(capsys, *args):
    assert main(["info", *map(str, args), "--json"]) == 0
    out, err = capsys.readouterr()
    return json.loads(out), err


def test_info_agrees_with_nibabel_on_every_totalseg_file(totalseg_dir, capsys):
    files = sorted(totalseg_dir.glob("*.nii*"))
    assert len(files) >= 5
    for path in files:
        report, _ = _info_json(capsys, path)
        img = nib.load(str(path))
        canon = nib.as_closest_canonical(img)
        assert report["shape"] == list(canon.shape), path.name
        assert report["spacing"] == pytest.approx([float(z) for z in canon.header.get_zooms()[:3]]), path.name
        assert report["source_orientation"] == "".join(nib.aff2axcodes(img.affine)), path.name
        assert report["dtype"] == str(img.get_data_dtype()), path.name
        data = np.asanyarray(img.dataobj)
        assert (report["min"], report["max"]) == (data.min(), data.max()), path.name
        if "seg" in path.name:  # label files are recognised by name and integer type
            values, counts = np.unique(data, return_counts=True)
            assert report["labels"] == {str(v): int(c) for v, c in zip(values, counts) if v != 0}
            voxel_ml = float(np.prod(img.header.get_zooms()[:3])) / 1000.0
            for v, c in report["labels"].items():
                assert report["volumes_ml"][v] == pytest.approx(c * voxel_ml, abs=1e-4)
        else:
            assert "labels" not in report


def test_info_text_on_the_real_labels(totalseg_dir, capsys):
    assert main(["info", str(totalseg_dir / "example_seg_mr.nii.gz")]) == 0
    out = capsys.readouterr().out
    assert "117 × 91 × 20" in out and "LPS" in out and "labels" in out
    assert "3 × 3 × 3 mm" in out


def test_labels_flag_forces_a_label_table(tmp_path, capsys):
    arr = np.zeros((4, 4, 4), np.int16)
    arr[0, 0, :2] = -5
    arr[1:3, 1:3, 1:3] = 1000
    nib.save(nib.Nifti1Image(arr, np.diag([2.0, 2.0, 2.0, 1.0])), str(tmp_path / "organs.nii.gz"))
    plain, _ = _info_json(capsys, tmp_path / "organs.nii.gz")
    assert "labels" not in plain and plain["kind"] == "volume"
    forced, _ = _info_json(capsys, tmp_path / "organs.nii.gz", "--labels")
    assert forced["kind"] == "labels"
    assert forced["labels"] == {"-5": 2, "1000": 8}
    assert forced["volumes_ml"] == {"-5": 0.016, "1000": 0.064}
    assert forced["background_voxels"] == 64 - 10


def test_volume_flag_overrides_the_name_hint(totalseg_dir, capsys):
    report, _ = _info_json(capsys, totalseg_dir / "example_seg.nii.gz", "--volume")
    assert report["kind"] == "volume" and "labels" not in report
    assert main(["info", str(totalseg_dir / "example_seg.nii.gz"), "--labels", "--volume"]) == 2


def test_like_checks_the_labels_grid(totalseg_dir, capsys):
    report, _ = _info_json(capsys, totalseg_dir / "example_seg.nii.gz", "--like",
                           totalseg_dir / "example_ct_sm.nii.gz")
    assert report["kind"] == "labels" and len(report["labels"]) == 41
    assert main(["info", str(totalseg_dir / "example_seg.nii.gz"), "--like",
                 str(totalseg_dir / "example_mr_sm.nii.gz")]) == 2
    err = capsys.readouterr().err
    assert "labels grid does not match" in err and "example_mr_sm.nii.gz" in err


def test_labels_file_after_the_volume_reads_as_in_view_and_render(totalseg_dir, capsys):
    """``info CT --labels SEG`` (how view and render spell it) describes SEG on CT's grid."""
    ct, seg = totalseg_dir / "example_ct_sm.nii.gz", totalseg_dir / "example_seg.nii.gz"
    report, _ = _info_json(capsys, ct, "--labels", seg)
    assert report["kind"] == "labels" and report["path"].endswith("example_seg.nii.gz")
    assert report["like"] == str(ct) and len(report["labels"]) == 41
    before, _ = _info_json(capsys, "--labels", seg)  # the flag before the path: as before
    assert before["kind"] == "labels" and before["labels"] == report["labels"]
    assert main(["info", str(totalseg_dir / "example_ct.nii.gz"), "--labels", str(seg)]) == 2
    assert "labels grid does not match" in capsys.readouterr().err
    assert main(["info", str(ct), "--labels", str(seg), "--like", str(ct)]) == 2
    assert "give the volume once" in capsys.readouterr().err


def test_labels_flag_on_float_data_is_a_clean_error(tmp_path, capsys):
    np.save(tmp_path / "f.npy", np.full((3, 3, 3), 0.5))
    assert main(["info", str(tmp_path / "f.npy"), "--labels"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tagcast: error:") and "f.npy" in err


def test_dicom_info_reports_modality_units_and_orientation(tmp_path, capsys):
    write_dicom_series(tmp_path / "ct", coronal_geometry())
    report, err = _info_json(capsys, tmp_path / "ct")
    assert report["modality"] == "CT" and report["units"] == "HU"
    assert report["source_orientation"] == "RIA"
    assert report["spacing"] == pytest.approx([0.75, 1.6, 2.5])
    assert err == ""


def test_warnings_go_to_stderr_and_into_the_json(tmp_path, capsys):
    np.save(tmp_path / "v.npy", np.zeros((3, 4, 5), np.float32))
    report, err = _info_json(capsys, tmp_path / "v.npy")
    assert err.startswith("tagcast: warning: NumPy arrays carry no geometry")
    assert report["warnings"] and "no geometry" in report["warnings"][0]


def test_volume_over_the_gl_limit_is_reported_with_a_warning(tmp_path, capsys):
    np.save(tmp_path / "long.npy", np.zeros((2049, 2, 2), np.uint8))
    report, err = _info_json(capsys, tmp_path / "long.npy")
    assert report["shape"] == [2049, 2, 2]
    assert "axis x has 2049 voxels, more than the GL texture limit of 2048" in err
    with pytest.raises(TagcastError, match="axis x has 2049 voxels.*crop or downsample"):
        check_gl_texture_size(report["shape"])
    check_gl_texture_size((2048, 2048, 2048))  # at the limit is fine


def test_info_needs_a_path_or_demo(capsys):
    assert main(["info"]) == 2
    assert "give either a PATH or --demo" in capsys.readouterr().err


def test_info_demo_reports_volume_and_labels(capsys):
    report, _ = _info_json(capsys, "--demo")
    assert report["kind"] == "demo" and len(report["shape"]) == 3
    assert report["units"] == "HU"
    assert report["min"] < -900 and report["max"] > 300  # air and bone in HU
    assert len(report["labels"]) >= 9
    assert set(report["labels"]) == set(report["volumes_ml"])
    assert all(n > 0 for n in report["labels"].values())


def test_stored_integers_scaled_on_reading_say_both_types(tmp_path, capsys):
    """An RT dose or a NIfTI with a fractional scl_slope stores integers that are scaled on
    reading: ``dtype`` stays the file's type and the text says the values are scaled (WALK5:
    'dtype uint32' beside a value range of 0.795 … 1.254 read as a contradiction)."""
    img = nib.Nifti1Image(np.arange(60, dtype=np.int16).reshape(3, 4, 5), np.eye(4))
    img.header.set_slope_inter(0.25, 0)
    path = tmp_path / "scaled.nii.gz"
    nib.save(img, str(path))
    report, _ = _info_json(capsys, path)
    assert report["dtype"] == "int16" and report["values_dtype"] == "float32"
    assert report["max"] == pytest.approx(59 * 0.25)
    assert main(["info", str(path)]) == 0
    assert "dtype        int16 as stored; values scaled to float32" in capsys.readouterr().out
    plain = tmp_path / "plain.nii.gz"
    nib.save(nib.Nifti1Image(np.arange(60, dtype=np.int16).reshape(3, 4, 5), np.eye(4)), str(plain))
    report, _ = _info_json(capsys, plain)
    assert report["dtype"] == "int16" and "values_dtype" not in report
