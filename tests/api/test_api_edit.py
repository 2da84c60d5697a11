"""The label-editing API: arrays or loaded volumes in, label values out, spacing from the file."""

import math

import numpy as np
import pytest

import tagcast
from tagcast.errors import TagcastError


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    import nibabel as nib

    d = tmp_path_factory.mktemp("edit_api")
    ct = np.full((20, 22, 18), -1000, np.int16)
    ct[4:16, 5:17, 3:15] = 50
    seg = np.zeros(ct.shape, np.int16)
    seg[6:14, 7:15, 5:13] = 30                 # file value 30 on 2 × 1 × 0.5 mm voxels
    seg[1:3, 1:3, 1:3] = 400
    affine = np.diag([2.0, 1.0, 0.5, 1.0])
    nib.save(nib.Nifti1Image(ct, affine), d / "ct.nii.gz")
    nib.save(nib.Nifti1Image(seg, affine), d / "seg.nii.gz")
    return d


def test_loaded_labels_keep_file_values_and_spacing(files):
    vol = tagcast.load_volume(files / "ct.nii.gz")
    lab = tagcast.load_labels(files / "seg.nii.gz", like=vol)
    arr = lab.original()
    grown = tagcast.margin(lab, 30, 2.0)
    assert isinstance(grown, np.ndarray) and set(np.unique(grown)) == {0, 30, 400}
    assert np.array_equal(grown, tagcast.margin(arr, 30, 2.0, spacing=lab.spacing))
    assert not np.array_equal(grown, tagcast.margin(arr, 30, 2.0))     # a bare array: 1 mm voxels
    with pytest.raises(TagcastError, match="carries its own spacing"):
        tagcast.margin(lab, 30, 2.0, spacing=(1, 1, 1))
    rows = tagcast.object_stats(lab, vol)
    assert [r.value for r in rows] == [30, 400]
    assert rows[0].voxels == 8 * 8 * 8 and rows[0].volume_ml == pytest.approx(512 * 1.0 / 1000)
    assert rows[0].mean == 50 and rows[1].mean == -1000 and rows[0].surface_mm2 > 0


def test_every_tool_through_the_api():
    lab = np.zeros((12, 12, 12), np.uint8)
    lab[0, 3:9, 3:9] = lab[10, 4:8, 4:8] = 2
    filled = tagcast.fill_between_slices(lab)
    assert all((filled[z] == 2).any() for z in range(11))
    cube = np.zeros((12, 12, 12), np.uint8)
    cube[2:10, 2:10, 2:10] = 5
    assert (tagcast.hollow(cube, 5, 1.0) == 5).sum() == 8 ** 3 - 6 ** 3
    assert (tagcast.smooth(cube, 5, method="opening", mm=3.0) == 5).sum() < 8 ** 3
    assert (tagcast.logical("invert", cube, 5) == 5).sum() == 12 ** 3 - 8 ** 3
    img = np.arange(12 ** 3, dtype=float).reshape(cube.shape)
    assert tagcast.threshold(img, 10, 19).sum() == 10
    assert (tagcast.threshold(img, 0, 99, labels=cube, value=7) == 7).sum() == 100
    cut = tagcast.scissors(cube, [(0, 0), (0, 5.5), (11, 5.5), (11, 0)], axis=0)
    assert (cut == 5).sum() == 8 * 8 * 4
    rows = tagcast.object_stats(cube, img, surface=False)
    assert rows[0].voxels == 512 and math.isnan(rows[0].surface_mm2)


def test_grow_on_arrays_and_volumes():
    img = np.zeros((1, 20, 20))
    img[0, :, 10:] = 100.0
    seeds = np.zeros(img.shape, np.uint8)
    seeds[0, 5, 2] = 3
    seeds[0, 5, 17] = 9
    out = tagcast.grow(img, seeds, background=9)
    assert out[0, 15, 5] == 3 and out[0, 15, 15] == 0
    assert np.array_equal(tagcast.grow(img, seeds, background=9, method="growcut") != 0, out != 0)
    with pytest.raises(TagcastError, match="method 'fast'"):
        tagcast.grow(img, seeds, method="fast")
    with pytest.raises(TagcastError, match="seeds are empty"):
        tagcast.grow(img, np.zeros(img.shape, np.uint8))


def test_backend_errors_are_tagcast_errors():
    lab = np.zeros((4, 4, 4), np.uint8)
    lab[1, 1, 1] = 1
    with pytest.raises(TagcastError, match="value 2 does not occur"):
        tagcast.margin(lab, 2, 1.0)
    with pytest.raises(TagcastError, match="method 'blur'"):
        tagcast.smooth(lab, 1, method="blur")
    with pytest.raises(TagcastError, match=r"b shape \(2, 2\) differs from the labels shape \(4, 4, 4\)"):
        tagcast.logical("add", lab, 1, np.zeros((2, 2), bool))
