"""`tagcast grow`: NIfTI / NRRD / .seg.nrrd out, --background/--labels/--mask, clean errors."""

import numpy as np
import pytest
from tagcast.cli.main import main


def _nifti(path, data, spacing=(1.0, 1.0, 1.0)):
    import nibabel as nib
    nib.save(nib.Nifti1Image(data, np.diag(list(spacing) + [1.0])), str(path))
    return str(path)


def _read(path):
    import nibabel as nib
    return np.asarray(nib.load(str(path)).dataobj)


@pytest.fixture
def case(tmp_path):
    img = np.zeros((20, 20, 20), np.int16)
    img[:, :, 10:] = 100
    seeds = np.zeros(img.shape, np.uint8)
    seeds[5, 5, 3] = 3
    seeds[5, 5, 16] = 9
    return tmp_path, _nifti(tmp_path / "img.nii.gz", img), _nifti(tmp_path / "seeds.nii.gz", seeds)


def test_grow_writes_objects_and_background_zero(case, capsys):
    tmp, img, seeds = case
    out = tmp / "out.nii.gz"
    assert main(["grow", img, "--seeds", seeds, "-o", str(out), "--background", "9"]) == 0
    lab = _read(out)
    assert lab.shape == (20, 20, 20) and set(np.unique(lab).tolist()) == {0, 3}
    assert np.all(lab[:, :, :10] == 3) and np.all(lab[:, :, 10:] == 0)
    assert "1 object grown" in capsys.readouterr().out


@pytest.mark.parametrize("method", ["geodesic", "growcut", "blobs"])
def test_nrrd_output_and_method(case, method):
    import nrrd
    tmp, img, seeds = case
    out = tmp / "out.nrrd"
    assert main(["grow", img, "--seeds", seeds, "-o", str(out), "--method", method]) == 0
    data, _ = nrrd.read(str(out))
    assert set(np.unique(data).tolist()) == {3, 9}


def test_seg_nrrd_output_carries_lut_names(case):
    tmp, img, seeds = case
    out = tmp / "out.seg.nrrd"
    assert main(["grow", img, "--seeds", seeds, "-o", str(out), "--lut", "totalseg"]) == 0
    text = out.read_bytes()[:4000].decode("latin-1")
    assert "Segment0_Name" in text and "Segment1_Name" in text


def test_existing_labels_kept_and_mask(case):
    tmp, img, seeds = case
    labels = np.zeros((20, 20, 20), np.uint8)
    labels[15:, 15:, 0:5] = 44
    mask = np.ones((20, 20, 20), np.uint8)
    mask[:, :2, :] = 0
    out = tmp / "out.nii.gz"
    assert main(["grow", img, "--seeds", seeds, "-o", str(out), "--background", "9",
                 "--labels", _nifti(tmp / "lab.nii.gz", labels),
                 "--mask", _nifti(tmp / "mask.nii.gz", mask)]) == 0
    lab = _read(out)
    assert np.all(lab[15:, 15:, 0:5] == 44) and np.all(lab[:, :2, :] == 0)
    assert np.all(lab[:, 2:, :10][labels[:, 2:, :10] == 0] == 3)


def _error(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("tagcast: error:") and "\n" not in err and "Traceback" not in err
    return err


def test_seeds_on_another_grid(case, capsys):
    tmp, img, _ = case
    bad = _nifti(tmp / "bad.nii.gz", np.ones((10, 20, 20), np.uint8))
    err = _error(capsys, ["grow", img, "--seeds", bad, "-o", str(tmp / "o.nii.gz")])
    assert "--seeds" in err and "grid does not match" in err
    assert not (tmp / "o.nii.gz").exists()


def test_empty_seeds_file(case, capsys):
    tmp, img, _ = case
    empty = _nifti(tmp / "empty.nii.gz", np.zeros((20, 20, 20), np.uint8))
    err = _error(capsys, ["grow", img, "--seeds", empty, "-o", str(tmp / "o.nii.gz")])
    assert "no painted voxels" in err


def test_seeds_with_no_object_value(case, capsys):
    tmp, img, _ = case
    only_bg = np.zeros((20, 20, 20), np.uint8)
    only_bg[2, 2, 2] = 9
    path = _nifti(tmp / "bg.nii.gz", only_bg)
    err = _error(capsys, ["grow", img, "--seeds", path, "-o", str(tmp / "o.nii.gz"),
                          "--background", "9"])
    assert "only the background value 9" in err


def test_absent_background_value(case, capsys):
    tmp, img, seeds = case
    err = _error(capsys, ["grow", img, "--seeds", seeds, "-o", str(tmp / "o.nii.gz"),
                          "--background", "7"])
    assert "background value 7 is not among the seed values (3, 9)" in err


def test_existing_output_kept_and_unknown_format(case, capsys):
    tmp, img, seeds = case
    out = tmp / "o.nii.gz"
    out.write_bytes(b"keep")
    assert "already exists" in _error(capsys, ["grow", img, "--seeds", seeds, "-o", str(out)])
    assert out.read_bytes() == b"keep"
    assert "output format" in _error(capsys, ["grow", img, "--seeds", seeds, "-o",
                                              str(tmp / "o.xyz")])


def test_2d_png_in_and_out_and_a_3d_name_refused_before_the_grow(tmp_path, capsys):
    from PIL import Image

    img = np.zeros((40, 40), np.uint8)
    img[:, 20:] = 200
    seeds = np.zeros((40, 40), np.uint8)
    seeds[5, 5], seeds[5, 35] = 1, 2
    Image.fromarray(img).save(tmp_path / "i.png")
    Image.fromarray(seeds).save(tmp_path / "s.png")
    out = tmp_path / "o.png"
    argv = ["grow", str(tmp_path / "i.png"), "--seeds", str(tmp_path / "s.png"),
            "--background", "2"]
    assert main(argv + ["-o", str(out)]) == 0
    lab = np.array(Image.open(out))
    assert lab[20, 5] == 1 and lab[20, 30] == 0
    err = _error(capsys, argv + ["-o", str(tmp_path / "o.nii.gz")])
    assert "use a .png name" in err and "grown" not in capsys.readouterr().out


# ---- a mask folder out: one NIfTI per object, what the mask-folder reader reads --------------
def test_mask_folder_output_round_trips_through_the_reader(case, capsys):
    from tagcast.io import load_labels, load_volume

    tmp, img, seeds = case
    ref = tmp / "ref.nii.gz"
    assert main(["grow", img, "--seeds", seeds, "-o", str(ref), "--lut", "totalseg"]) == 0
    out = str(tmp / "masks") + "/"
    assert main(["grow", img, "--seeds", seeds, "-o", out, "--lut", "totalseg"]) == 0
    from tagcast.model.lut_presets import totalseg_names

    names = totalseg_names()
    files = sorted(p.name for p in (tmp / "masks").iterdir())
    assert files == sorted(f"{names[v]}.nii.gz" for v in (3, 9))
    assert not [p for p in tmp.iterdir() if p.name.startswith(".tagcast-")]   # no temporaries
    back = load_labels(tmp / "masks", like=load_volume(img))
    np.testing.assert_array_equal(back.original(), _read(ref))       # the same values, voxels
    assert back.metadata["lut"].entry(3).name == names[3]


def _no_grow(monkeypatch):
    import tagcast.segmentation as seg

    def fail(*a, **k):
        raise AssertionError("the grow ran before the output was checked")

    monkeypatch.setattr(seg, "grow_from_seeds", fail)


def test_a_mask_folder_output_is_checked_before_the_grow(case, capsys, monkeypatch):
    tmp, img, seeds = case
    _no_grow(monkeypatch)
    other = tmp / "desktop"
    other.mkdir()
    (other / "notes.txt").write_text("keep me")
    assert main(["grow", img, "--seeds", seeds, "-o", str(other) + "/", "--force"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "notes.txt" in err and "not a mask file" in err
    assert (other / "notes.txt").read_text() == "keep me"
    assert main(["grow", img, "--seeds", seeds, "-o", str(tmp / "no" / "masks") + "/"]) == 2
    assert "does not exist" in capsys.readouterr().err
    (tmp / "masks").mkdir()
    (tmp / "masks" / "old.nii.gz").write_bytes(b"")
    assert main(["grow", img, "--seeds", seeds, "-o", str(tmp / "masks") + "/"]) == 2
    assert "use --force" in capsys.readouterr().err


def test_force_replaces_a_mask_folder_whole(case):
    tmp, img, seeds = case
    masks = tmp / "masks"
    masks.mkdir()
    (masks / "stale_structure.nii.gz").write_bytes(b"old")
    assert main(["grow", img, "--seeds", seeds, "-o", str(masks) + "/", "--force"]) == 0
    assert sorted(p.name for p in masks.iterdir()) == ["label_3.nii.gz", "label_9.nii.gz"]
    assert not [p for p in tmp.iterdir() if p.name.startswith(".tagcast-")]


def test_an_existing_folder_without_the_slash_is_refused(case, capsys, monkeypatch):
    tmp, img, seeds = case
    _no_grow(monkeypatch)
    (tmp / "out").mkdir()
    assert main(["grow", img, "--seeds", seeds, "-o", str(tmp / "out"), "--force"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "end the name with /" in err
    assert not list((tmp / "out").iterdir())
