"""NIfTI, NRRD (both spaces), TIFF (with/without spacing), NumPy and 2D images."""

from __future__ import annotations

import nibabel as nib
import nrrd
import numpy as np
import pytest
import tifffile
from PIL import Image

from tagcast.errors import TagcastError
from tagcast.io import load_volume

RNG = np.random.default_rng(7)
LPS_AFFINE = np.array([[-0.8, 0, 0, 40.0], [0, -1.2, 0, 25.0], [0, 0, 2.5, -60.0], [0, 0, 0, 1]])


# ---- NIfTI ---------------------------------------------------------------------------------
def test_nifti_stored_lps_is_flipped_to_ras_like_nibabel(tmp_path):
    data = RNG.integers(-1000, 2000, (6, 7, 5)).astype(np.int16)
    path = tmp_path / "lps.nii.gz"
    nib.save(nib.Nifti1Image(data, LPS_AFFINE), str(path))
    vol = load_volume(path)
    canon = nib.as_closest_canonical(nib.load(str(path)))
    assert vol.source_orientation == "LPS"
    np.testing.assert_array_equal(vol.data, np.asanyarray(canon.dataobj))
    np.testing.assert_allclose(vol.affine, canon.affine, atol=1e-5)
    assert vol.spacing == pytest.approx((0.8, 1.2, 2.5))
    assert vol.data.dtype == np.int16 and vol.data.flags.c_contiguous


def test_nifti_permuted_axes_are_reordered(tmp_path):
    data = RNG.random((4, 5, 6)).astype(np.float32)
    aff = np.array([[0, 0, 3.0, 0], [2.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, 0, 1]])  # axes: A, I, R
    path = tmp_path / "perm.nii"
    nib.save(nib.Nifti1Image(data, aff), str(path))
    vol = load_volume(path)
    assert vol.source_orientation == "AIR"
    assert vol.data.shape == (6, 4, 5)
    assert vol.spacing == pytest.approx((3.0, 2.0, 1.0))
    assert vol.data[1, 2, 0] == pytest.approx(data[2, 4, 1])  # y flipped: 5-1-0 = 4


def test_nifti_4d_singleton_is_squeezed_and_real_4d_refused(tmp_path):
    data = RNG.random((4, 5, 6, 1)).astype(np.float32)
    nib.save(nib.Nifti1Image(data, np.eye(4)), str(tmp_path / "one.nii"))
    assert load_volume(tmp_path / "one.nii").data.shape == (4, 5, 6)
    nib.save(nib.Nifti1Image(np.zeros((4, 5, 6, 3), np.float32), np.eye(4)), str(tmp_path / "t.nii"))
    with pytest.raises(TagcastError, match=r"4 dimensions .*4×5×6×3"):
        load_volume(tmp_path / "t.nii")


def test_nifti_scaling_is_applied(tmp_path):
    img = nib.Nifti1Image(np.arange(24, dtype=np.int16).reshape(2, 3, 4), np.eye(4))
    img.header.set_slope_inter(2.0, -10.0)
    nib.save(img, str(tmp_path / "s.nii"))
    vol = load_volume(tmp_path / "s.nii")
    assert vol.data.dtype == np.float32
    assert vol.value_range() == (-10.0, 36.0)


def test_nifti_in_microns_is_converted_to_mm(tmp_path):
    img = nib.Nifti1Image(np.zeros((3, 4, 5), np.uint16), np.diag([200.0, 200.0, 1000.0, 1.0]))
    img.header.set_xyzt_units("micron")
    nib.save(img, str(tmp_path / "um.nii"))
    vol = load_volume(tmp_path / "um.nii")
    assert vol.spacing == pytest.approx((0.2, 0.2, 1.0))
    assert any("micron" in w for w in vol.metadata["warnings"])


def test_nifti_without_orientation_says_so(tmp_path):
    img = nib.Nifti1Image(np.zeros((3, 4, 5), np.uint8), None)
    img.header.set_qform(None, code=0)
    img.header.set_sform(None, code=0)
    nib.save(img, str(tmp_path / "bare.nii"))
    vol = load_volume(tmp_path / "bare.nii")
    assert any("no qform/sform" in w for w in vol.metadata["warnings"])


# ---- NRRD ----------------------------------------------------------------------------------
@pytest.mark.parametrize("space", ["left-posterior-superior", "right-anterior-superior"])
def test_nrrd_both_spaces_load_to_the_same_geometry(tmp_path, space):
    data = RNG.integers(0, 500, (5, 6, 4)).astype(np.int16)
    ref = tmp_path / "ref.nii.gz"
    nib.save(nib.Nifti1Image(data, LPS_AFFINE), str(ref))  # RAS affine of an LPS-stored scan
    flip = np.array([-1.0, -1.0, 1.0]) if space.startswith("left") else np.ones(3)
    header = {"space": space,
              "space directions": (LPS_AFFINE[:3, :3] * flip[:, None]).T,
              "space origin": LPS_AFFINE[:3, 3] * flip, "encoding": "gzip"}
    nrrd.write(str(tmp_path / "v.nrrd"), data, header)
    vol, expected = load_volume(tmp_path / "v.nrrd"), load_volume(ref)
    np.testing.assert_array_equal(vol.data, expected.data)
    np.testing.assert_allclose(vol.affine, expected.affine, atol=1e-6)
    assert vol.source_orientation == "LPS"


def test_detached_nhdr(tmp_path):
    data = RNG.integers(0, 9, (3, 4, 5)).astype(np.uint8)
    nrrd.write(str(tmp_path / "v.nhdr"), data, {"space": "RAS", "space directions": np.eye(3) * 2},
               detached_header=True)
    vol = load_volume(tmp_path / "v.nhdr")
    np.testing.assert_array_equal(vol.data, data)
    assert vol.spacing == (2.0, 2.0, 2.0)
    (tmp_path / "v.raw.gz").unlink(missing_ok=True)
    for f in tmp_path.iterdir():
        if f.suffix != ".nhdr":
            f.unlink()
    with pytest.raises(TagcastError, match="v.nhdr.*missing"):
        load_volume(tmp_path / "v.nhdr")


def test_nrrd_without_space_assumes_1mm_and_says_so(tmp_path):
    nrrd.write(str(tmp_path / "bare.nrrd"), np.zeros((3, 4, 5), np.float32))
    vol = load_volume(tmp_path / "bare.nrrd")
    assert vol.spacing == (1.0, 1.0, 1.0)
    assert any("assumed 1 mm" in w for w in vol.metadata["warnings"])


# ---- TIFF ----------------------------------------------------------------------------------
def test_tiff_stack_with_imagej_spacing(tmp_path):
    zyx = RNG.integers(0, 4000, (5, 6, 7)).astype(np.uint16)
    tifffile.imwrite(str(tmp_path / "s.tif"), zyx, imagej=True, resolution=(1 / 0.25, 1 / 0.5),
                     metadata={"spacing": 2.0, "unit": "um", "axes": "ZYX"})
    vol = load_volume(tmp_path / "s.tif")
    assert vol.data.shape == (7, 6, 5)  # x, y, z
    assert vol.data[3, 2, 1] == zyx[1, 2, 3]
    assert vol.spacing == pytest.approx((0.25e-3, 0.5e-3, 2.0e-3))  # µm → mm
    assert vol.metadata["warnings"] == []


def test_ome_tiff_physical_sizes(tmp_path):
    tifffile.imwrite(str(tmp_path / "s.ome.tif"), np.zeros((5, 6, 7), np.uint16),
                     metadata={"axes": "ZYX", "PhysicalSizeX": 0.3, "PhysicalSizeY": 0.4,
                               "PhysicalSizeZ": 2.0, "PhysicalSizeZUnit": "mm"})
    vol = load_volume(tmp_path / "s.ome.tif")
    assert vol.data.shape == (7, 6, 5)
    assert vol.spacing == pytest.approx((0.3e-3, 0.4e-3, 2.0))  # x, y default µm; z in mm
    assert vol.metadata["warnings"] == []


def test_tiff_stack_with_resolution_tags_in_cm(tmp_path):
    zyx = np.zeros((3, 4, 5), np.uint8)
    tifffile.imwrite(str(tmp_path / "cm.tif"), zyx, photometric="minisblack", resolution=(20, 20),
                     resolutionunit="CENTIMETER")
    vol = load_volume(tmp_path / "cm.tif")
    assert vol.spacing[:2] == pytest.approx((0.5, 0.5))
    assert any("no slice spacing" in w for w in vol.metadata["warnings"])


def test_tiff_stack_without_spacing_warns_1mm(tmp_path):
    tifffile.imwrite(str(tmp_path / "plain.tif"), np.zeros((3, 4, 5), np.float32), photometric="minisblack")
    vol = load_volume(tmp_path / "plain.tif")
    assert vol.spacing == (1.0, 1.0, 1.0)
    assert any("no voxel size; assumed 1 mm" in w for w in vol.metadata["warnings"])


def test_planar_rgb_tiff_is_a_colour_image(tmp_path):
    planes = np.stack([np.full((4, 5), v, np.uint8) for v in (10, 20, 30)])
    tifffile.imwrite(str(tmp_path / "rgb.tif"), planes, photometric="rgb", planarconfig="separate")
    vol = load_volume(tmp_path / "rgb.tif")
    assert vol.is_2d and vol.data.shape == (4, 5, 3) and tuple(vol.data[0, 0]) == (10, 20, 30)


def test_2d_tiff_is_an_image(tmp_path):
    tifffile.imwrite(str(tmp_path / "one.tif"), np.arange(20, dtype=np.uint16).reshape(4, 5))
    vol = load_volume(tmp_path / "one.tif")
    assert vol.is_2d and vol.data.shape == (4, 5) and vol.data.dtype == np.float32
    assert vol.data[3, 4] == 19


# ---- NumPy ---------------------------------------------------------------------------------
def test_npy_is_ras_1mm_with_a_warning(tmp_path):
    arr = RNG.random((3, 4, 5))
    np.save(tmp_path / "a.npy", arr)
    vol = load_volume(tmp_path / "a.npy")
    np.testing.assert_allclose(vol.data, arr.astype(np.float32))
    assert vol.data.dtype == np.float32
    np.testing.assert_array_equal(vol.affine, np.eye(4))
    assert any("no geometry" in w for w in vol.metadata["warnings"])


@pytest.mark.parametrize("name", ["o.npy", "o.npz"])
def test_an_array_of_python_objects_is_named_as_such_never_unpickled(tmp_path, name):
    # the .npy said "cannot read this as a NumPy file (ValueError: Array can't be
    # memory-mapped …); the file is corrupt", which it is not
    arr = np.array([{"a": 1}, None], dtype=object)
    (np.save if name.endswith(".npy") else lambda p, a: np.savez(p, data=a))(tmp_path / name, arr)
    with pytest.raises(TagcastError, match="holds Python objects .*save a numeric array"):
        load_volume(tmp_path / name)


def test_npz_with_spacing_or_affine(tmp_path):
    arr = RNG.integers(0, 5, (3, 4, 5)).astype(np.uint8)
    np.savez(tmp_path / "s.npz", volume=arr, spacing=[0.5, 0.5, 3.0])
    vol = load_volume(tmp_path / "s.npz")
    assert vol.spacing == (0.5, 0.5, 3.0) and vol.metadata["warnings"] == []
    np.savez(tmp_path / "a.npz", data=arr, affine=LPS_AFFINE)
    vol = load_volume(tmp_path / "a.npz")
    assert vol.source_orientation == "LPS"
    np.testing.assert_array_equal(vol.data, arr[::-1, ::-1, :])
    np.savez(tmp_path / "many.npz", a=arr, b=arr)
    with pytest.raises(TagcastError, match="several arrays"):
        load_volume(tmp_path / "many.npz")


def test_npy_1d_is_refused(tmp_path):
    np.save(tmp_path / "line.npy", np.arange(10.0))
    with pytest.raises(TagcastError, match="line.npy: the data is 1D"):
        load_volume(tmp_path / "line.npy")


# ---- 2D images -----------------------------------------------------------------------------
@pytest.mark.parametrize("ext", ["png", "jpg"])
def test_grey_and_rgb_images(tmp_path, ext):
    grey = (np.add.outer(np.arange(16), np.arange(20)) * 6).astype(np.uint8)
    rgb = np.stack([grey, 255 - grey, np.full_like(grey, 128)], axis=-1)
    Image.fromarray(grey).save(tmp_path / f"g.{ext}", quality=100)
    Image.fromarray(rgb).save(tmp_path / f"c.{ext}", quality=100)
    g, c = load_volume(tmp_path / f"g.{ext}"), load_volume(tmp_path / f"c.{ext}")
    assert g.is_2d and g.data.shape == (16, 20) and g.data.dtype == np.uint8
    assert c.data.shape == (16, 20, 3) and c.channel_axis == -1 and c.spacing == (1.0, 1.0)
    tol = 0 if ext == "png" else 12  # JPEG is lossy
    assert np.abs(g.data.astype(int) - grey).max() <= tol
    assert np.abs(c.data.astype(int) - rgb).max() <= tol


def test_png_16bit_and_dpi_spacing(tmp_path):
    arr = (np.arange(30, dtype=np.uint16).reshape(5, 6) * 1000)
    Image.fromarray(arr).save(tmp_path / "d.png", dpi=(254, 254))
    vol = load_volume(tmp_path / "d.png")
    assert vol.data.dtype == np.float32 and vol.data.max() == 29000
    assert vol.spacing == pytest.approx((0.1, 0.1), rel=1e-3)


def test_rgba_png_drops_alpha(tmp_path):
    rgba = np.zeros((4, 4, 4), np.uint8)
    rgba[..., 0], rgba[..., 3] = 200, 10
    Image.fromarray(rgba, "RGBA").save(tmp_path / "a.png")
    vol = load_volume(tmp_path / "a.png")
    assert vol.data.shape == (4, 4, 3) and vol.data[0, 0, 0] == 200
