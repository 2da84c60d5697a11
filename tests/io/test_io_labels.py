"""Label loading (compaction of any integer dtype, grid check) and the atomic label writers."""

from __future__ import annotations

import os

import nibabel as nib
import nrrd
import numpy as np
import pytest
from PIL import Image

from tagcast.errors import TagcastError
from tagcast.io import load_labels, load_volume, write_labels, write_volume

AFFINE = np.array([[-0.7, 0, 0, 10.0], [0, -0.7, 0, 20.0], [0, 0, 3.0, -5.0], [0, 0, 0, 1]])


def _labels_array(dtype, values, shape=(6, 5, 4), seed=0):
    rng = np.random.default_rng(seed)
    return rng.choice(np.asarray(values), size=shape).astype(dtype)


@pytest.mark.parametrize("dtype,values", [
    ("uint32", [0, 7, 4_000_000_000, 123_456]),      # microscopy instance labels
    ("int16", [0, -3, -1, 250, 9]),                  # negative values
    ("uint8", [0, 5, 117, 200]),                      # sparse organ codes
    ("int64", [-2**40, 0, 2**40]),
])
def test_any_integer_dtype_is_compacted_and_round_trips(tmp_path, dtype, values):
    arr = _labels_array(dtype, values)
    src = tmp_path / "in.nii.gz"
    nib.save(nib.Nifti1Image(arr, AFFINE, dtype=arr.dtype), str(src))
    vol_like = load_volume(src)
    labels = load_labels(src, like=vol_like)
    present = sorted(set(np.unique(arr).tolist()) - {0})
    assert labels.values.tolist() == [0] + present
    assert labels.ids.max() == len(present) and labels.ids.dtype == np.uint8
    assert labels.metadata["source_dtype"] == dtype
    np.testing.assert_array_equal(labels.original(), vol_like.data)
    for ext in ("nii.gz", "nii", "nrrd"):
        out = write_labels(labels, tmp_path / f"out.{ext}")
        back = load_labels(out, like=vol_like)
        np.testing.assert_array_equal(back.values, labels.values)
        np.testing.assert_array_equal(back.ids, labels.ids)
        np.testing.assert_allclose(back.affine, labels.affine, atol=1e-5)


def test_written_dtype_is_the_smallest_that_fits(tmp_path):
    arr = _labels_array("int64", [0, 3, 300])
    labels = load_labels(_save(tmp_path / "a.nii", arr))
    out = write_labels(labels, tmp_path / "small.nii.gz")
    assert nib.load(str(out)).get_data_dtype() == np.uint16
    data, header = nrrd.read(str(write_labels(labels, tmp_path / "small.nrrd")))
    assert data.dtype == np.uint16 and header["space"] == "right-anterior-superior"


def test_many_labels_use_uint16_ids(tmp_path):
    arr = np.arange(40 * 40 * 2, dtype=np.uint32).reshape(40, 40, 2) * 3
    labels = load_labels(_save(tmp_path / "many.nii", arr))
    assert labels.ids.dtype == np.uint16 and labels.n_ids == arr.size  # 0 plus 3199 others


def test_float_labels_with_integral_values_are_accepted(tmp_path):
    arr = _labels_array("float32", [0.0, 2.0, 5.0])
    labels = load_labels(_save(tmp_path / "f.nii", arr))
    assert labels.values.tolist() == [0, 2, 5]
    assert labels.metadata["file_dtype"] == "float32"
    bad = arr + 0.5
    with pytest.raises(TagcastError, match="fr.nii: labels must be integers.*fractional"):
        load_labels(_save(tmp_path / "fr.nii", bad))


def test_grid_mismatch_names_both_files_shapes_and_affines(tmp_path):
    vol = load_volume(_save(tmp_path / "ct.nii.gz", np.zeros((6, 5, 4), np.int16)))
    other = _save(tmp_path / "seg_small.nii.gz", np.zeros((6, 5, 3), np.uint8))
    with pytest.raises(TagcastError) as err:
        load_labels(other, like=vol)
    msg = str(err.value)
    assert "seg_small.nii.gz" in msg and "ct.nii.gz" in msg and "6×5×3" in msg and "6×5×4" in msg
    assert "\n" not in msg
    shifted = AFFINE.copy()
    shifted[0, 3] += 2.0
    moved = tmp_path / "seg_moved.nii.gz"
    nib.save(nib.Nifti1Image(np.zeros((6, 5, 4), np.uint8), shifted), str(moved))
    with pytest.raises(TagcastError, match="affine"):
        load_labels(moved, like=vol)
    tiny = AFFINE.copy()
    tiny[0, 3] += 1e-4  # float32 rounding in another tool: still the same grid
    ok = tmp_path / "seg_ok.nii.gz"
    nib.save(nib.Nifti1Image(np.zeros((6, 5, 4), np.uint8), tiny), str(ok))
    assert load_labels(ok, like=vol).ids.shape == (6, 5, 4)


def test_2d_labels_round_trip_through_png(tmp_path):
    arr = np.array([[0, 3, 3], [700, 0, 3]], np.uint16)
    Image.fromarray(arr).save(tmp_path / "l.png")
    image = load_volume(tmp_path / "l.png")
    labels = load_labels(tmp_path / "l.png", like=image)
    assert labels.values.tolist() == [0, 3, 700]
    out = write_labels(labels, tmp_path / "back.png")
    np.testing.assert_array_equal(np.array(Image.open(out)), arr)
    with pytest.raises(TagcastError, match="2D labels are written as PNG"):
        write_labels(labels, tmp_path / "back.nii.gz")


# ---- atomic writing ------------------------------------------------------------------------
def test_existing_file_is_not_overwritten_without_force(tmp_path):
    labels = load_labels(_save(tmp_path / "a.nii", _labels_array("uint8", [0, 1, 2])))
    target = tmp_path / "out.nii.gz"
    target.write_bytes(b"precious")
    with pytest.raises(TagcastError, match="out.nii.gz: already exists; use --force"):
        write_labels(labels, target)
    assert target.read_bytes() == b"precious"
    write_labels(labels, target, force=True)
    np.testing.assert_array_equal(load_labels(target).ids, labels.ids)


def test_failed_write_leaves_no_partial_file_and_keeps_the_old_one(tmp_path, monkeypatch):
    labels = load_labels(_save(tmp_path / "a.nii", _labels_array("uint8", [0, 1, 2])))
    target = tmp_path / "out.nrrd"
    target.write_bytes(b"old")
    import tagcast.io.nrrd_io as nrrd_io

    def exploding_write(data, affine, tmp_path_):
        with open(tmp_path_, "wb") as fh:
            fh.write(b"NRRD0005\npartial")  # half a file, then the disk "fills up"
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(nrrd_io, "write", exploding_write)
    before = sorted(os.listdir(tmp_path))
    with pytest.raises(TagcastError, match="out.nrrd: could not write.*No space left.*unchanged"):
        write_labels(labels, target, force=True)
    assert sorted(os.listdir(tmp_path)) == before  # no temporary file left behind
    assert target.read_bytes() == b"old"
    with pytest.raises(TagcastError):
        write_labels(labels, tmp_path / "new.nrrd")
    assert not (tmp_path / "new.nrrd").exists()


def test_bad_output_names(tmp_path):
    labels = load_labels(_save(tmp_path / "a.nii", _labels_array("uint8", [0, 1])))
    with pytest.raises(TagcastError, match="end it with .nii.gz"):
        write_labels(labels, tmp_path / "x.vtk")
    with pytest.raises(TagcastError, match="does not exist; create it first"):
        write_labels(labels, tmp_path / "nowhere" / "x.nii")


def test_write_volume_round_trip(tmp_path):
    data = np.random.default_rng(3).normal(size=(4, 5, 6)).astype(np.float32)
    vol = load_volume(_save(tmp_path / "v.nii", data))
    for ext in ("nii.gz", "nrrd"):
        back = load_volume(write_volume(vol, tmp_path / f"w.{ext}"))
        np.testing.assert_array_equal(back.data, vol.data)
        np.testing.assert_allclose(back.affine, vol.affine, atol=1e-5)
        assert back.source_orientation == "RAS"


def _save(path, arr):
    nib.save(nib.Nifti1Image(arr, AFFINE, dtype=arr.dtype), str(path))
    return path
