"""A mask folder keeps the labels' own values (issue 23: 1 liver, 2 spleen, 3 kidney_left were
read back as 5, 1, 3 — TotalSegmentator's class IDs); TotalSegmentator numbering only when asked."""

from __future__ import annotations

import nibabel as nib
import numpy as np
import pytest

from tagcast.errors import TagcastError
from tagcast.io import load_labels, write_labels
from tagcast.model.labels import labels_from_array
from tagcast.model.lut import LookupTable

AFFINE = np.diag([2.0, 2.0, 3.0, 1.0])


def _three_organs(values=(1, 2, 3)):
    data = np.zeros((10, 8, 6), np.uint8)
    data[0:3, 0:3, 0:3], data[4:7, 4:7, 1:4], data[8:10, 0:2, 3:6] = values
    labels = labels_from_array(data, affine=AFFINE, spacing=(2.0, 2.0, 3.0))
    names = LookupTable.for_values(list(values), names=dict(zip(values, ("liver", "spleen",
                                                                         "kidney_left"))))
    return data, labels, names


def test_saved_masks_read_back_with_the_files_values(tmp_path):
    data, labels, names = _three_organs()
    out = write_labels(labels, str(tmp_path / "masks") + "/", lut=names)
    back = load_labels(out)
    np.testing.assert_array_equal(back.original(), data)           # 1, 2, 3 — not 5, 1, 3
    assert {v: e.name for v, e in back.metadata["lut"].entries.items()} == {
        1: "liver", 2: "spleen", 3: "kidney_left"}
    masks = sorted(out.iterdir())
    assert [np.unique(np.asarray(nib.load(str(p)).dataobj)).tolist() for p in masks] == [[0, 1]] * 3


def test_big_and_negative_values_survive_the_folder(tmp_path):
    data = np.zeros((6, 6, 6), np.int32)
    data[0:2], data[3:5] = -7, 70000
    labels = labels_from_array(data, affine=AFFINE, spacing=(2.0, 2.0, 3.0))
    back = load_labels(write_labels(labels, str(tmp_path / "m") + "/"))
    np.testing.assert_array_equal(back.original(), data)


def test_totalsegmentator_numbering_when_asked(tmp_path):
    data, labels, names = _three_organs()
    out = write_labels(labels, str(tmp_path / "ts") + "/", lut=names, mask_numbering="totalseg")
    back = load_labels(out)
    expect = np.select([data == 1, data == 2, data == 3], [5, 1, 3], 0)  # liver, spleen, kidney
    np.testing.assert_array_equal(back.original(), expect)


def test_totalsegmentator_numbering_needs_class_names_and_writes_nothing_otherwise(tmp_path):
    _, labels, _ = _three_organs()
    with pytest.raises(TagcastError, match="label_1.nii.gz.*not"):
        write_labels(labels, str(tmp_path / "x") + "/", mask_numbering="totalseg")
    assert not (tmp_path / "x").exists()


def test_a_folder_with_one_mask_without_its_value_falls_back_to_the_names(tmp_path):
    """Mixed folders (a TotalSegmentator mask added to one tagcast wrote) read as before."""
    data, labels, names = _three_organs()
    out = write_labels(labels, str(tmp_path / "mixed") + "/", lut=names)
    extra = np.zeros(data.shape, np.uint8)
    extra[5:7, 0:2, 0:2] = 1
    nib.save(nib.Nifti1Image(extra, AFFINE), str(out / "stomach.nii.gz"))
    back = load_labels(out)
    assert {e.name: v for v, e in back.metadata["lut"].entries.items()} == {
        "liver": 5, "spleen": 1, "kidney_left": 3, "stomach": 6}


def test_relabel_keeps_the_values_in_a_mask_folder_unless_asked(tmp_path, capsys):
    from tagcast.cli.main import main

    data, labels, names = _three_organs()
    src = tmp_path / "seg.nii.gz"
    write_labels(labels, src)
    lut = tmp_path / "names.json"
    from tagcast.model.lut_files import save_lut

    save_lut(names, lut)
    assert main(["relabel", str(src), "-o", str(tmp_path / "a") + "/", "--map", "3:4",
                 "--lut", str(lut)]) == 0
    kept = load_labels(tmp_path / "a").original()
    np.testing.assert_array_equal(kept, np.where(data == 3, 4, data))
    assert main(["relabel", str(src), "-o", str(tmp_path / "b") + "/", "--map", "3:4",
                 "--lut", str(lut), "--totalseg-numbering"]) == 0
    ts = load_labels(tmp_path / "b").original()
    np.testing.assert_array_equal(ts, np.select([data == 1, data == 2, data == 3], [5, 1, 3], 0))
    capsys.readouterr()
    assert main(["relabel", str(src), "-o", str(tmp_path / "c.nii.gz"), "--map", "3:4",
                 "--totalseg-numbering"]) == 2
    assert "--totalseg-numbering is for a mask folder" in capsys.readouterr().err


def test_grow_with_totalseg_numbering_refuses_unnamed_objects_before_growing(tmp_path, capsys,
                                                                           monkeypatch):
    from tagcast.cli.main import main
    import tagcast.segmentation as seg

    image = np.zeros((12, 12, 8), np.int16)
    image[2:6] = 100
    nib.save(nib.Nifti1Image(image, AFFINE), str(tmp_path / "ct.nii.gz"))
    seeds = np.zeros(image.shape, np.uint8)
    seeds[3, 3, 3], seeds[9, 9, 3] = 1, 2
    nib.save(nib.Nifti1Image(seeds, AFFINE), str(tmp_path / "seeds.nii.gz"))
    grown = []
    monkeypatch.setattr(seg, "grow_from_seeds", lambda *a, **k: grown.append(1))
    code = main(["grow", str(tmp_path / "ct.nii.gz"), "--seeds", str(tmp_path / "seeds.nii.gz"),
                 "-o", str(tmp_path / "out") + "/", "--totalseg-numbering"])
    assert code == 2 and not grown                       # refused before the work
    assert "TotalSegmentator numbering needs every object named" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
