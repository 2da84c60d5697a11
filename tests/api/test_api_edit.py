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


def test_grow_of_a_viewer_segmentation_grows_its_seed_layer(tmp_path):
    """tagcast.grow(vol, load_labels('organs.seg.nrrd')) on a segmentation the viewer saved took
    its objects as the seeds (every voxel labelled, no background, the saved seeds ignored),
    where `tagcast grow --seeds organs.seg.nrrd` grows the seed layer: the same file now gives
    the same labels through both."""
    from tagcast.cli.main import main

    from tests.cli.test_grow_seeds_from_a_viewer_segmentation import (
        assert_grown_from_the_seed_layer, viewer_segmentation)

    image, vol, seg = viewer_segmentation(tmp_path)
    grown = tagcast.grow(vol, tagcast.load_labels(seg, like=vol))
    assert_grown_from_the_seed_layer(grown)
    out = tmp_path / "cli.nii.gz"
    assert main(["grow", str(image), "--seeds", str(seg), "-o", str(out)]) == 0
    assert np.array_equal(grown, tagcast.load_labels(out, like=vol).original())


def test_object_stats_of_array_labels_take_the_volume_images_spacing(files):
    """object_stats(labels_array, volume) counted mL and mm² on 1 mm voxels although the Volume
    says 2 x 1 x 0.5 mm (the same 512 voxels: 0.512 mL is right only by chance of 1 mm³ voxels;
    the surface was wrong); now the array takes the Volume's spacing, as the LabelVolume does."""
    vol = tagcast.load_volume(files / "ct.nii.gz")
    lab = tagcast.load_labels(files / "seg.nii.gz", like=vol)
    from_volume = tagcast.object_stats(lab, vol)
    from_array = tagcast.object_stats(lab.original(), vol)
    assert [(r.value, r.voxels, r.volume_ml, r.surface_mm2) for r in from_array] == \
        [(r.value, r.voxels, r.volume_ml, r.surface_mm2) for r in from_volume]
    explicit = tagcast.object_stats(lab.original(), vol.data, spacing=(1, 1, 1))   # said: 1 mm
    assert explicit[0].volume_ml == pytest.approx(0.512)


def test_a_margin_or_kernel_under_one_voxel_is_refused_not_a_silent_no_op():
    """margin(lab, v, 1.0) and smooth(lab, v, 'median', 3.0) on 3 mm voxels returned the labels
    unchanged without a word (the Edit tab refuses both, saying why)."""
    lab = np.zeros((12, 12, 12), np.uint8)
    lab[3:9, 3:9, 3:9] = 5
    lab[6, 6, 9] = 5                                          # a spike a median would remove
    sp = (3.0, 3.0, 3.0)
    for mm in (1.0, 0.0, -2.0):
        with pytest.raises(TagcastError, match="under one voxel here \\(3 mm\\)"):
            tagcast.margin(lab, 5, mm, spacing=sp)
    assert (tagcast.margin(lab, 5, 3.0, spacing=sp) == 5).sum() > (lab == 5).sum()
    for method in ("median", "opening", "closing"):
        with pytest.raises(TagcastError, match="1 voxel here .* use 6 mm or more"):
            tagcast.smooth(lab, 5, method=method, mm=3.0, spacing=sp)
    assert tagcast.smooth(lab, 5, method="median", mm=6.0, spacing=sp)[6, 6, 9] == 0
    assert tagcast.smooth(lab, 5, method="median", mm=3.0)[6, 6, 9] == 0    # 1 mm voxels: 3 across
