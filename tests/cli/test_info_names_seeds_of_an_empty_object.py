"""`tagcast info organs.seg.nrrd` on a viewer segmentation whose object has seeds but no voxels
(seeds painted and not grown yet, or its voxels moved to another object by Logical add): the
seed table listed the target without its name (`3  54` and nothing), though the file names the
empty segment ('kidney_right'); the names come from the file's segments now."""

import json

import numpy as np
from tagcast.cli.main import main

from tests.cli.test_stats_cli import _nifti


def _viewer_segmentation(tmp_path):
    from tagcast.io import load_volume, write_labels
    from tagcast.model.labels import LabelVolume
    from tagcast.model.lut import LookupTable

    image = _nifti(tmp_path / "img.nii.gz", np.zeros((10, 10, 6), np.int16), spacing=(1, 1, 1))
    vol = load_volume(image)
    ids = np.zeros((10, 10, 6), np.uint8)
    ids[2:5, 2:5, 2:4] = 1                                  # object 1 'liver' has voxels
    labels = LabelVolume(ids, np.array([0, 1, 3]), vol.affine, vol.spacing)   # 3: none
    lut = LookupTable.for_values([1, 3], names={1: "liver", 3: "kidney_right"})
    seeds = np.zeros(ids.shape, np.int32)
    seeds[3, 3, 3], seeds[7, 7, 3], seeds[8, 1, 3] = 1, 3, -1
    seg = tmp_path / "organs.seg.nrrd"
    write_labels(labels, seg, like=vol, lut=lut, seeds=seeds)
    return seg


def test_the_seed_table_names_an_object_without_voxels(tmp_path, capsys):
    seg = _viewer_segmentation(tmp_path)
    assert main(["info", str(seg)]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line.split()[2:] for line in out.splitlines()[-3:]}
    assert rows == {"background": [], "1": ["liver"], "3": ["kidney_right"]}, out
    assert main(["info", str(seg), "--json"]) == 0
    seeds = json.loads(capsys.readouterr().out)["seeds"]
    assert seeds["targets"] == {"background": 1, "1": 1, "3": 1}
    assert seeds["names"] == {"3": "kidney_right"}     # 'liver' is in label_names already
