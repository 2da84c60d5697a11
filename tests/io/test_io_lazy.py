"""Lazy sources: uncompressed NIfTI and .npy are memory-mapped, reoriented as views, never written."""

import nibabel as nib
import numpy as np
import pytest

from tagcast.io import load_labels, load_volume
from tagcast.model.labels import compact_labels
from tagcast.model.volume import data_range, file_mapping, release_pages


def _nifti(path, data, affine):
    img = nib.Nifti1Image(data, affine)
    img.set_sform(affine, code=1)
    img.set_qform(affine, code=1)
    nib.save(img, str(path))
    return path


@pytest.fixture
def ras_nii(tmp_path):
    rng = np.random.default_rng(3)
    data = rng.integers(-1000, 2000, size=(23, 17, 11)).astype(np.int16)
    return _nifti(tmp_path / "ct.nii", data, np.diag([0.8, 0.9, 2.0, 1.0])), data


def test_uncompressed_nifti_is_mapped_and_same_as_nibabel(ras_nii):
    path, data = ras_nii
    vol = load_volume(path)
    assert file_mapping(vol.data) is not None
    assert np.array_equal(vol.data, data)
    assert vol.value_range() == (float(data.min()), float(data.max()))


def test_lps_nifti_is_a_flipped_view_equal_to_nibabel_canonical(tmp_path):
    rng = np.random.default_rng(4)
    data = rng.integers(0, 500, size=(9, 8, 7)).astype(np.int16)
    aff = np.diag([-1.0, -1.5, 2.0, 1.0])
    path = _nifti(tmp_path / "lps.nii", data, aff)
    vol = load_volume(path)
    ref = nib.as_closest_canonical(nib.load(str(path)))
    assert file_mapping(vol.data) is not None
    assert np.array_equal(vol.data, np.asarray(ref.dataobj))
    assert np.allclose(vol.affine, ref.affine)


def test_edits_of_a_mapped_volume_stay_in_memory_and_survive_page_release(ras_nii):
    path, data = ras_nii
    before = path.read_bytes()
    vol = load_volume(path)
    vol.data[3, 4, 5] = 1234
    release_pages(vol.data)
    assert vol.data[3, 4, 5] == 1234           # the edited copy-on-write page was kept
    assert path.read_bytes() == before          # the file is never written


def test_gz_nifti_is_read_into_memory(tmp_path):
    data = np.arange(60, dtype=np.int16).reshape(3, 4, 5)
    vol = load_volume(_nifti(tmp_path / "a.nii.gz", data, np.eye(4)))
    assert file_mapping(vol.data) is None and (vol.data.flags.c_contiguous or vol.data.flags.f_contiguous)


def test_npy_is_mapped(tmp_path):
    data = np.arange(4 * 5 * 6, dtype=np.float32).reshape(4, 5, 6)
    np.save(tmp_path / "v.npy", data)
    vol = load_volume(tmp_path / "v.npy")
    assert file_mapping(vol.data) is not None and np.array_equal(vol.data, data)


def test_compact_file_labels_are_not_copied_and_others_are_remapped(tmp_path):
    lab = np.zeros((12, 10, 8), np.uint8)
    lab[2:6] = 1
    lab[7:] = 2
    path = _nifti(tmp_path / "seg.nii", lab, np.eye(4))
    labels = load_labels(path)
    assert file_mapping(labels.ids) is not None           # 0..2, all present: the file itself
    assert np.array_equal(labels.ids, lab) and labels.values.tolist() == [0, 1, 2]
    sparse = np.asfortranarray(lab * 40)                  # 0, 40, 80: remapped, layout kept
    ids, values = compact_labels(sparse)
    assert values.tolist() == [0, 40, 80] and np.array_equal(values[ids], sparse)
    assert ids.flags.f_contiguous


def test_data_range_by_chunks_equals_numpy(ras_nii):
    path, data = ras_nii
    vol = load_volume(path)
    assert data_range(vol.data, chunk_voxels=50) == (float(data.min()), float(data.max()))


def test_uncompressed_tiff_stack_is_mapped_and_compressed_is_read(tmp_path):
    import tifffile

    stack = np.arange(5 * 6 * 7, dtype=np.uint16).reshape(5, 6, 7)   # (page, row, col)
    tifffile.imwrite(tmp_path / "s.tif", stack)
    tifffile.imwrite(tmp_path / "z.tif", stack, compression="zlib")
    for name, mapped in (("s.tif", True), ("z.tif", False)):
        vol = load_volume(tmp_path / name)
        assert (file_mapping(vol.data) is not None) == mapped, name
        assert np.array_equal(vol.data, stack.transpose(2, 1, 0)), name
