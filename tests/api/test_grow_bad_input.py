"""Bad input to ``tagcast.grow`` (``method="auto"`` and ``"sobel-watershed"`` included) and to
``SeedGrower``'s options of this session (BADIN's sweep): a clear TagcastError, never a
MemoryError nor a result computed on something else than what was given."""

from __future__ import annotations

import numpy as np
import pytest

import tagcast
from tagcast.errors import TagcastError
from tagcast.segmentation import SegmentationError
from tagcast.segmentation.grow import SeedGrower


def _image_and_seeds():
    img = np.zeros((20, 20, 10), np.float32)
    img[10:] = 10.0
    seeds = np.zeros(img.shape, np.uint8)
    seeds[3, 3, 3], seeds[15, 15, 5] = 1, 2
    return img, seeds


@pytest.mark.parametrize("method", ["auto", "sobel-watershed", "adaptive"])
def test_a_complex_image_is_refused(method):
    """It grew on the real part (numpy's ComplexWarning only), exit as if all were well."""
    img, seeds = _image_and_seeds()
    with pytest.raises(TagcastError, match="image must be real, got dtype complex64; grow on "
                                           r"its magnitude \(numpy.abs\)"):
        tagcast.grow(img + 1j * img[::-1], seeds, method=method)


@pytest.mark.parametrize("method", ["auto", "sobel-watershed"])
def test_finite_values_beyond_float32_are_said_as_such(method):
    """A float64 image of finite 1e300-scale values was 'image has NaN or infinite values'."""
    img, seeds = _image_and_seeds()
    with pytest.raises(TagcastError, match=r"image values reach 1e\+301, beyond the float32 range"):
        tagcast.grow(img.astype(np.float64) * 1e300, seeds, method=method)


@pytest.mark.parametrize("option", ["relief_floor", "relief_sigma"])
def test_an_absurd_relief_sigma_is_refused_not_a_memory_error(option):
    """SeedGrower(img, relief_floor=1e9) died of MemoryError (a 60 GB Gaussian kernel)."""
    img, seeds = _image_and_seeds()
    with pytest.raises(SegmentationError, match=f"{option} must be at most 64 voxels"):
        SeedGrower(img, **{option: 1e9}).grow(seeds)
    assert SeedGrower(img, **{option: 64}).method == "adaptive-walk"   # the bound is taken


def test_relief_floor_true_is_not_one_voxel():
    img, _ = _image_and_seeds()
    with pytest.raises(SegmentationError, match="relief_floor must be a positive number of voxels"):
        SeedGrower(img, relief_floor=True)
