"""`tagcast grow IMAGE --seeds organs.seg.nrrd -o grown.seg.nrrd` on the viewer's saved
segmentation (the MR walk): the objects came out as 'label 1'… although the seeds file names
them (liver, spleen…; a mask folder OUT got label_1.nii.gz…), and the seeds were not in OUT, so
opening it in the viewer to correct it started without them.  Now the seeds file's names name
OUT's objects when neither --lut nor --labels does, and a .seg.nrrd OUT keeps the seeds it grew
from as its seed layer (background seeds as the viewer keeps them)."""

import numpy as np
from tagcast.cli.main import main

from tests.cli.test_stats_cli import _nifti


def _image(tmp_path):
    img = np.zeros((24, 24, 12), np.int16)
    img[2:10, 2:10, :] = 300
    img[14:22, 14:22, :] = 600
    return _nifti(tmp_path / "img.nii.gz", img, spacing=(1.0, 1.0, 1.0))


def test_a_viewer_segmentations_names_and_seeds_go_into_the_grown_file(tmp_path, capsys):
    from tagcast.io import load_labels, load_volume, write_labels
    from tagcast.model.labels import labels_from_array
    from tagcast.model.lut import LookupTable

    image = _image(tmp_path)
    vol = load_volume(image)
    objects = np.zeros((24, 24, 12), np.uint8)
    objects[1:23, 1:23, :] = 1
    objects[20:23, 20:23, :] = 2
    seeds = np.zeros(objects.shape, np.int32)
    seeds[5, 5, 6], seeds[18, 18, 6], seeds[12, 2, 6] = 1, 2, -1
    seg = tmp_path / "organs.seg.nrrd"
    write_labels(labels_from_array(objects, affine=vol.affine, spacing=vol.spacing), seg, like=vol,
                 lut=LookupTable.for_values([1, 2], names={1: "liver", 2: "spleen"}), seeds=seeds)
    out = tmp_path / "grown.seg.nrrd"
    assert main(["grow", str(image), "--seeds", str(seg), "-o", str(out)]) == 0
    grown = load_labels(out, like=vol)
    assert {v: e.name for v, e in grown.metadata["lut"].entries.items()} == {1: "liver", 2: "spleen"}
    assert np.array_equal(grown.metadata["seeds"], seeds)          # the viewer reads them back
    assert main(["grow", str(image), "--seeds", str(seg), "-o", str(tmp_path / "masks") + "/"]) == 0
    assert sorted(p.name for p in (tmp_path / "masks").iterdir()) == ["liver.nii.gz", "spleen.nii.gz"]


def test_painted_seeds_with_a_background_value_are_kept_as_the_viewers_seed_layer(tmp_path):
    from tagcast.io import load_labels, load_volume

    image = _image(tmp_path)
    vol = load_volume(image)
    painted = np.zeros((24, 24, 12), np.int16)
    painted[5, 5, 6], painted[18, 18, 6], painted[12, 2, 6] = 3, 7, 255
    seeds = _nifti(tmp_path / "strokes.nii.gz", painted, spacing=(1.0, 1.0, 1.0))
    out = tmp_path / "grown.seg.nrrd"
    assert main(["grow", str(image), "--seeds", str(seeds), "--background", "255", "-o", str(out)]) == 0
    kept = load_labels(out, like=vol).metadata["seeds"]
    assert (kept[5, 5, 6], kept[18, 18, 6], kept[12, 2, 6]) == (3, 7, -1)
    assert int((kept != 0).sum()) == 3
    nii = tmp_path / "grown.nii.gz"                       # other formats carry no seed layer
    assert main(["grow", str(image), "--seeds", str(seeds), "--background", "255", "-o", str(nii)]) == 0
