"""`tagcast grow IMAGE --seeds organs.seg.nrrd` with the viewer's saved segmentation (objects
plus the seed layer it keeps since seeds survive Accept): the objects were taken as the seeds —
every object voxel a seed, no background — and the seeds saved with them were ignored, exit 0.
The seed layer is what grows (its background seeds as the background)."""

import numpy as np
from tagcast.cli.main import main

from tests.cli.test_stats_cli import _nifti


def viewer_segmentation(tmp_path):
    """(image path, its Volume, organs.seg.nrrd): an overgrown accepted object 1 over two bright
    squares A (300) and B (600), saved as the viewer saves it, with a seed layer (A, B and one
    background seed)."""
    from tagcast.io import load_volume, write_labels
    from tagcast.model.labels import labels_from_array

    img = np.zeros((24, 24, 12), np.int16)
    img[2:10, 2:10, :] = 300                # object A
    img[14:22, 14:22, :] = 600              # object B
    image = _nifti(tmp_path / "img.nii.gz", img, spacing=(1.0, 1.0, 1.0))
    vol = load_volume(image)
    objects = np.zeros(img.shape, np.uint8)
    objects[1:23, 1:23, :] = 1              # an overgrown object 1, as accepted
    seeds = np.zeros(img.shape, np.int32)
    seeds[5, 5, 6], seeds[18, 18, 6], seeds[12, 2, 6] = 1, 2, -1   # A, B, background
    seg = tmp_path / "organs.seg.nrrd"
    write_labels(labels_from_array(objects, affine=vol.affine, spacing=vol.spacing), seg,
                 like=vol, seeds=seeds)
    return image, vol, seg


def assert_grown_from_the_seed_layer(grown):
    """What growing :func:`viewer_segmentation`'s seed layer gives: A, B, the background."""
    assert grown[5, 5, 6] == 1 and grown[18, 18, 6] == 2 and grown[12, 2, 6] == 0
    assert (grown[14:22, 14:22, :] == 2).mean() > 0.9


def test_the_seed_layer_of_a_viewer_segmentation_is_grown(tmp_path, capsys):
    from tagcast.io import load_labels

    image, vol, seg = viewer_segmentation(tmp_path)
    out = tmp_path / "grown.nii.gz"
    assert main(["grow", str(image), "--seeds", str(seg), "-o", str(out)]) == 0
    assert_grown_from_the_seed_layer(load_labels(out, like=vol).original())
    assert "seed layer" in capsys.readouterr().err
