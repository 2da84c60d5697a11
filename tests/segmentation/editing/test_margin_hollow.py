"""Margin and Hollow against brute-force ball dilation / erosion, anisotropic spacing included."""

import numpy as np
import pytest
from scipy import ndimage as ndi
from tagcast.segmentation.editing import EditingError, hollow, margin
from tagcast.segmentation.editing._validate import ball


def _blob(ndim, seed=0):
    rng = np.random.default_rng(seed)
    shape = (20, 22) if ndim == 2 else (14, 16, 18)
    noise = ndi.gaussian_filter(rng.normal(size=shape), 2.0)
    lab = np.zeros(shape, np.uint8)
    lab[noise > 0.05] = 3
    lab[tuple(slice(0, 4) for _ in shape)] = 5   # another object in a corner
    return lab


SPACINGS = {2: [(1.0, 1.0), (0.7, 1.6)], 3: [(1.0, 1.0, 1.0), (0.8, 0.8, 2.5)]}


@pytest.mark.parametrize("ndim", [2, 3])
@pytest.mark.parametrize("mm", [1.0, 2.4, 3.0])
def test_margin_grow_equals_ball_dilation(ndim, mm):
    for sp in SPACINGS[ndim]:
        lab = _blob(ndim)
        out = margin(lab, 3, mm, spacing=sp)
        ref = ndi.binary_dilation(lab == 3, structure=ball(mm, sp))
        assert np.array_equal(out == 3, ref & (lab != 5) | (lab == 3))
        assert np.array_equal(out == 5, lab == 5)           # the other object keeps its voxels
        assert out.dtype == lab.dtype and (lab == _blob(ndim)).all()   # input untouched


@pytest.mark.parametrize("ndim", [2, 3])
@pytest.mark.parametrize("mm", [1.0, 2.4])
def test_margin_shrink_equals_ball_erosion(ndim, mm):
    for sp in SPACINGS[ndim]:
        lab = _blob(ndim)
        out = margin(lab, 3, -mm, spacing=sp)
        ref = ndi.binary_erosion(lab == 3, structure=ball(mm, sp), border_value=1)
        assert np.array_equal(out == 3, ref)
        assert np.array_equal(out == 5, lab == 5)
        assert ((out == 0) == ((lab == 0) | ((lab == 3) & ~ref))).all()


def test_margin_overwrite_takes_other_objects_only_when_asked():
    lab = np.zeros((1, 10, 10), np.uint8)
    lab[0, 2:5, 2:5] = 1
    lab[0, 5, 2:5] = 2
    assert (margin(lab, 1, 1.0)[0, 5, 2:5] == 2).all()
    assert (margin(lab, 1, 1.0, overwrite=True)[0, 5, 2:5] == 1).all()


def test_margin_in_mm_on_anisotropic_voxels():
    lab = np.zeros((21, 21, 21), np.uint8)
    lab[10, 10, 10] = 1
    out = margin(lab, 1, 4.0, spacing=(2.0, 1.0, 0.5))
    z, y, x = np.nonzero(out == 1)
    assert (z.min(), z.max()) == (8, 12) and (y.min(), y.max()) == (6, 14) and (x.min(), x.max()) == (2, 18)


@pytest.mark.parametrize("ndim", [2, 3])
@pytest.mark.parametrize("mm", [1.0, 2.0])
def test_hollow_is_object_minus_erosion(ndim, mm):
    for sp in SPACINGS[ndim]:
        lab = _blob(ndim, seed=1)
        out = hollow(lab, 3, mm, spacing=sp)
        inner = ndi.binary_erosion(lab == 3, structure=ball(mm, sp), border_value=1)
        assert np.array_equal(out == 3, (lab == 3) & ~inner)
        assert np.array_equal(out == 5, lab == 5)


def test_hollow_cube_shell_thickness():
    lab = np.zeros((12, 12, 12), np.int16)
    lab[1:11, 1:11, 1:11] = 7
    out = hollow(lab, 7, 2.0)
    assert (out == 7).sum() == 10 ** 3 - 6 ** 3 and out[5, 5, 5] == 0


def test_bad_arguments_name_what_is_wrong():
    lab = _blob(3)
    with pytest.raises(EditingError, match="does not occur"):
        margin(lab, 9, 1.0)
    with pytest.raises(EditingError, match="background"):
        margin(lab, 0, 1.0)
    with pytest.raises(EditingError, match="millimetres"):
        margin(lab, 3, "wide")
    with pytest.raises(EditingError, match="positive"):
        hollow(lab, 3, -1.0)
    with pytest.raises(EditingError, match="spacing must be 3"):
        margin(lab, 3, 1.0, spacing=(1, 1))
    with pytest.raises(EditingError, match=r"shape \(4,\)"):
        margin(np.zeros(4, np.uint8), 3, 1.0)
    with pytest.raises(EditingError, match="integer label values"):
        margin(lab.astype(float), 3, 1.0)


def test_a_shell_thinner_than_the_voxels_is_refused_not_the_whole_object_removed():
    """On 3 mm voxels a 2 mm shell holds no voxel centre: it removed the object whole (WALK,
    the viewer's default 2 mm Hollow on the shared CT)."""
    lab = np.zeros((12, 12, 12), np.uint8)
    lab[2:10, 2:10, 2:10] = 4
    with pytest.raises(EditingError, match="thinner than the voxels.*use 3 mm or more"):
        hollow(lab, 4, 2.0, spacing=(3.0, 3.0, 3.0))
    assert (hollow(lab, 4, 3.0, spacing=(3.0, 3.0, 3.0)) == 4).sum() == 8 ** 3 - 6 ** 3
    assert (hollow(lab, 4, 1.0, spacing=(1.0, 1.0, 3.0)) == 4).sum() > 0   # the finest axis counts
