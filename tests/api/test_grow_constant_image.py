"""An image of one value through the API: ``tagcast.grow`` gave one seed nearly every voxel
(3995 of 4000, any method) without a word, while ``tagcast grow`` refuses it (44a60a9).  Now
the grower refuses it, with the CLI's one-line message — one rule (``no_edges_reason``)."""

from __future__ import annotations

import numpy as np
import pytest
from tagcast.cli.main import main
from tagcast.segmentation import GROW_METHODS, SegmentationError
from tagcast.segmentation.grow import SeedGrower, grow_from_seeds

import tagcast
from tagcast.errors import TagcastError

MESSAGE = ("every voxel is 7: a grow follows the image's edges and this one has none; give the "
           "scan the seeds were painted on")


def _constant_and_seeds():
    img = np.full((20, 20, 10), 7, np.int16)
    seeds = np.zeros(img.shape, np.uint8)
    seeds[3, 3, 3], seeds[16, 16, 6] = 1, 2
    return img, seeds


@pytest.mark.parametrize("method", GROW_METHODS)
def test_the_api_refuses_a_constant_image_with_the_clis_message(method):
    img, seeds = _constant_and_seeds()
    with pytest.raises(TagcastError) as err:
        tagcast.grow(img, seeds, method=method)
    assert str(err.value) == MESSAGE
    with pytest.raises(SegmentationError) as err:          # a ValueError, one line
        grow_from_seeds(img, seeds, method=method)
    assert isinstance(err.value, ValueError) and str(err.value) == MESSAGE


def test_the_cli_says_the_same_line(tmp_path, capsys):
    import nibabel as nib

    img, seeds = _constant_and_seeds()
    nib.save(nib.Nifti1Image(img, np.eye(4)), tmp_path / "img.nii.gz")
    nib.save(nib.Nifti1Image(seeds, np.eye(4)), tmp_path / "seeds.nii.gz")
    argv = ["grow", str(tmp_path / "img.nii.gz"), "--seeds", str(tmp_path / "seeds.nii.gz"),
            "-o", str(tmp_path / "out.nii.gz")]
    assert main(argv) == 2
    assert capsys.readouterr().err.strip() == f"tagcast: error: {tmp_path / 'img.nii.gz'}: {MESSAGE}"


def test_seeds_everywhere_or_an_image_with_an_edge_still_grow():
    img, seeds = _constant_and_seeds()
    full = np.ones(img.shape, np.uint8)
    assert (SeedGrower(img).grow(full) == 1).all()           # nothing left to split: as painted
    img[10:] = 9
    out = tagcast.grow(img, seeds)
    assert out[3, 3, 3] == 1 and out[16, 16, 6] == 2
