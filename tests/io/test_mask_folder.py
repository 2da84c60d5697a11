"""A folder of per-structure binary masks (TotalSegmentator's output) read as one label volume."""

from __future__ import annotations

import nibabel as nib
import numpy as np
import pytest

from tagcast.cli.main import main
from tagcast.errors import TagcastError
from tagcast.io import detect_format, load_labels, load_volume, write_labels

AFFINE = np.array([[-1.5, 0, 0, 30.0], [0, 1.5, 0, -10.0], [0, 0, 3.0, 5.0], [0, 0, 0, 1]])
SHAPE = (9, 8, 5)


def _mask(slices, shape=SHAPE, dtype=np.uint8):
    m = np.zeros(shape, dtype)
    m[slices] = 1
    return m


def _save(path, arr, affine=AFFINE):
    nib.save(nib.Nifti1Image(arr, affine), str(path))
    return path


def _totalseg_folder(tmp_path):
    """Three TotalSegmentator class masks (one empty, as it writes every class) plus its JSON."""
    folder = tmp_path / "segmentations"
    folder.mkdir()
    _save(folder / "liver.nii.gz", _mask(np.s_[0:4, 0:4, 0:3]))
    _save(folder / "spleen.nii.gz", _mask(np.s_[5:9, 5:8, 1:4]))
    _save(folder / "gallbladder.nii.gz", _mask(np.s_[0:0]))
    (folder / "statistics.json").write_text("{}")
    return folder


def test_totalsegmentator_masks_get_their_class_ids_names_and_colours(tmp_path):
    folder = _totalseg_folder(tmp_path)
    assert detect_format(folder) == "mask-folder"
    labels = load_labels(folder)
    # TotalSegmentator "total" IDs: spleen 1, liver 5 (gallbladder 4 is empty: no object)
    assert labels.values.tolist() == [0, 1, 5]
    lut = labels.metadata["lut"]
    assert lut.entry(5).name == "liver" and lut.entry(1).name == "spleen"
    assert sorted(lut.entries) == [1, 5]
    assert labels.counts().tolist()[1:] == [4 * 3 * 3, 4 * 4 * 3]
    np.testing.assert_allclose(labels.affine, load_volume(folder / "liver.nii.gz").affine)
    masks = {m["name"]: m for m in labels.metadata["masks"]}
    assert masks["gallbladder"]["voxels"] == 0 and masks["liver"]["value"] == 5


def test_other_names_are_numbered_in_file_name_order(tmp_path):
    folder = tmp_path / "masks"
    folder.mkdir()
    _save(folder / "b_tumour.nii", _mask(np.s_[1:2, 1:2, 1:2]))
    _save(folder / "a_kidney.nii.gz", _mask(np.s_[3:5, 3:5, 0:2]))
    labels = load_labels(folder)
    lut = labels.metadata["lut"]
    assert [lut.entry(v).name for v in labels.values[1:]] == ["a_kidney", "b_tumour"]
    tumour = load_volume(folder / "b_tumour.nii").data != 0   # same RAS grid as the labels
    np.testing.assert_array_equal(labels.original() == 2, tumour)
    assert (labels.original() == 1).sum() == 8


def test_masks_read_on_the_volume_grid_match_the_multilabel_file(totalseg_dir, tmp_path):
    """TotalSegmentator's example labels split into one mask per class read back identically."""
    seg = nib.load(str(totalseg_dir / "example_seg.nii.gz"))
    data = np.asarray(seg.dataobj)
    from tagcast.model.lut_presets import totalseg_names

    names = totalseg_names()
    folder = tmp_path / "segmentations"
    folder.mkdir()
    for v in np.unique(data)[1:].tolist():
        _save(folder / f"{names[v]}.nii.gz", (data == v).astype(np.uint8), seg.affine)
    vol = load_volume(totalseg_dir / "example_ct_sm.nii.gz")
    from_masks = load_labels(folder, like=vol)
    from_file = load_labels(totalseg_dir / "example_seg.nii.gz", like=vol)
    np.testing.assert_array_equal(from_masks.original(), from_file.original())
    assert from_masks.metadata["lut"].entry(5).name == "liver"


def test_write_then_read_round_trips_values_and_names(tmp_path):
    folder = _totalseg_folder(tmp_path)
    labels = load_labels(folder)
    out = write_labels(labels, str(tmp_path / "copy") + "/")
    assert sorted(p.name for p in out.iterdir()) == ["liver.nii.gz", "spleen.nii.gz"]
    back = load_labels(out)
    np.testing.assert_array_equal(back.original(), labels.original())
    assert back.metadata["lut"].entry(5).name == "liver"
    with pytest.raises(TagcastError, match="already exists"):
        write_labels(labels, str(out) + "/")
    into = tmp_path / "existing"
    into.mkdir()
    assert write_labels(labels, into) == into      # an existing folder (Path drops a "/")
    assert sorted(p.name for p in into.iterdir()) == ["liver.nii.gz", "spleen.nii.gz"]


def test_labels_without_objects_are_not_written_as_an_empty_folder(tmp_path):
    from tagcast.model.labels import labels_from_array

    empty = labels_from_array(np.zeros(SHAPE, np.uint8), affine=AFFINE, spacing=(1.5, 1.5, 3.0))
    with pytest.raises(TagcastError, match="hold no objects"):
        write_labels(empty, str(tmp_path / "none") + "/")
    assert not (tmp_path / "none").exists()


def test_masks_on_mismatched_grids_are_a_one_line_error_naming_both(tmp_path, capsys):
    folder = tmp_path / "masks"
    folder.mkdir()
    _save(folder / "liver.nii.gz", _mask(np.s_[0:2, 0:2, 0:2]))
    _save(folder / "spleen.nii.gz", _mask(np.s_[0:2, 0:2, 0:2], shape=(9, 8, 6)))
    with pytest.raises(TagcastError, match=r"spleen\.nii\.gz: is on a different grid from "
                                           r"liver\.nii\.gz \(shape 9×8×6"):
        load_labels(folder)
    moved = AFFINE.copy()
    moved[0, 3] += 4.0
    _save(folder / "spleen.nii.gz", _mask(np.s_[0:2, 0:2, 0:2]), moved)
    with pytest.raises(TagcastError, match="different grid"):
        load_labels(folder)
    assert main(["info", str(folder), "--labels"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tagcast: error: ") and err.count("\n") == 1


def test_overlapping_masks_name_both_structures_and_the_voxel_count(tmp_path):
    folder = tmp_path / "masks"
    folder.mkdir()
    _save(folder / "liver.nii.gz", _mask(np.s_[0:4, 0:4, 0:2]))
    _save(folder / "tumour.nii.gz", _mask(np.s_[3:6, 3:6, 0:2]))
    with pytest.raises(TagcastError, match=r"overlapping masks: 'liver' and 'tumour' share 2 voxels"):
        load_labels(folder)


def test_a_4d_file_in_the_folder_is_refused(tmp_path):
    folder = tmp_path / "masks"
    folder.mkdir()
    _save(folder / "liver.nii.gz", _mask(np.s_[0:2, 0:2, 0:2]))
    _save(folder / "series.nii.gz", np.zeros(SHAPE + (2,), np.uint8))
    with pytest.raises(TagcastError, match=r"series\.nii\.gz: is not a 3D mask \(shape 9×8×5×2\)"):
        load_labels(folder)


def test_a_multilabel_file_in_the_folder_is_refused(tmp_path):
    folder = tmp_path / "masks"
    folder.mkdir()
    arr = _mask(np.s_[0:2, 0:2, 0:2])
    arr[5, 5, 3] = 7
    _save(folder / "all.nii.gz", arr)
    with pytest.raises(TagcastError, match=r"all\.nii\.gz: is not a binary mask"):
        load_labels(folder)


def test_the_labels_must_lie_on_the_volume_grid(tmp_path):
    folder = _totalseg_folder(tmp_path)
    other = tmp_path / "ct.nii.gz"
    _save(other, np.zeros((9, 8, 4), np.int16))
    with pytest.raises(TagcastError, match="labels grid does not match"):
        load_labels(folder, like=load_volume(other))


def test_a_folder_without_masks_is_still_a_dicom_folder(tmp_path):
    (tmp_path / "notes.txt").write_text("x")
    assert detect_format(tmp_path) == "dicom-folder"


def test_a_failed_folder_write_leaves_the_old_masks_and_no_temporary(tmp_path, monkeypatch):
    from tagcast.io import nifti

    folder = _totalseg_folder(tmp_path)
    labels = load_labels(folder)
    out = tmp_path / "out"
    write_labels(labels, str(out) + "/")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    calls = []

    def fail_second(data, affine, path, **kw):
        calls.append(path)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(data, affine, path, **kw)

    real = nifti.write
    monkeypatch.setattr(nifti, "write", fail_second)
    with pytest.raises(TagcastError, match="No space left.*existing folder is unchanged"):
        write_labels(labels, str(out) + "/", force=True)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".tagcast-")]


def test_a_dead_writers_temporary_folder_is_removed_by_the_next_write(tmp_path):
    folder = _totalseg_folder(tmp_path)
    labels = load_labels(folder)
    stale = tmp_path / ".tagcast-p999999999-0123abcd-out"      # no such process
    stale.mkdir()
    (stale / "liver.nii.gz").write_bytes(b"half")
    write_labels(labels, str(tmp_path / "out") + "/")
    assert not stale.exists() and (tmp_path / "out" / "liver.nii.gz").exists()
