"""Objects without voxels in the statistics: ``tagcast stats`` lists them as 0-voxel rows with
blank intensities; ``tagcast.object_stats`` of the loaded segmentation left them out (the same
file, a shorter table).  Now all three (CLI, API, the viewer's table) are one rule."""

import math

from tagcast.cli.main import main

import tagcast
from tests.cli.test_bad_input_sweep_seeds import EMPTY_SEGMENT, _damaged
from tests.cli.test_grow_seeds_from_a_viewer_segmentation import viewer_segmentation


def test_api_rows_are_the_cli_rows_empty_objects_included(tmp_path, capsys):
    image, vol, seg = viewer_segmentation(tmp_path)
    path = _damaged(seg, "with_empty.seg.nrrd", EMPTY_SEGMENT)      # segment 5: no voxels
    rows = tagcast.object_stats(tagcast.load_labels(path, like=vol), vol)
    assert [(r.value, r.voxels) for r in rows] == [(1, 22 * 22 * 12), (5, 0)]
    empty = rows[1]
    assert empty.volume_ml == 0.0 and empty.surface_mm2 == 0.0
    assert all(math.isnan(x) for x in (empty.mean, empty.sd, empty.min, empty.max))
    assert math.isnan(tagcast.object_stats(tagcast.load_labels(path), surface=False)[1].surface_mm2)

    csv = tmp_path / "cli.csv"
    assert main(["stats", str(path), "--image", str(image), "--csv", str(csv)]) == 0
    capsys.readouterr()
    from tagcast.segmentation.editing import stats_csv

    cli = csv.read_text().splitlines()
    assert cli[2].startswith("5,empty organ,0,0,,,,,")
    names = dict(line.split(",")[:2] for line in cli[1:])
    assert stats_csv(rows, {r.value: names[str(r.value)] for r in rows}).splitlines() == cli
