"""A viewer segmentation's grow seeds (the ``.seg.nrrd`` seed layer) survive ``tagcast relabel``
and ``tagcast islands``: their targets follow the objects, deleted objects' seeds go (said on
stdout), a non-.seg.nrrd output says in one warning line that it leaves them out, and
``tagcast info`` shows the layer."""

import json
from dataclasses import replace

import numpy as np
import pytest
from tagcast.cli.main import main
from tagcast.io import load_labels, load_volume, write_labels
from tagcast.io.seg_nrrd import BACKGROUND_SEED
from tagcast.model.labels import labels_from_array
from tagcast.model.lut import LookupTable


@pytest.fixture
def work(tmp_path):
    """A stored-LPS CT, objects 5 (two pieces: 120 and 8 voxels) and 9 (4 voxels), and seeds:
    one on each piece of 5, one on 9, two background seeds; saved as the viewer saves."""
    from tagcast.io.nifti import write as write_nifti

    img = np.random.default_rng(0).normal(100, 10, (20, 16, 12)).astype(np.int16)
    write_nifti(img, np.diag([-2.0, -2.0, 3.0, 1.0]), tmp_path / "ct.nii.gz")
    vol = load_volume(str(tmp_path / "ct.nii.gz"))
    labels = np.zeros(vol.data.shape, np.uint8)
    labels[2:8, 3:8, 2:6] = 5              # 120 voxels
    labels[12:14, 10:12, 8:10] = 5         # 8 voxels, a second piece
    labels[16:18, 2:4, 3] = 9              # 4 voxels
    seeds = np.zeros(vol.data.shape, np.int64)
    seeds[4, 5, 3] = 5
    seeds[12, 10, 8] = 5                   # on the small piece
    seeds[16, 2, 3] = 9
    seeds[18, 14, 1] = BACKGROUND_SEED
    seeds[0, 0, 0] = BACKGROUND_SEED
    lut = LookupTable.for_values([5, 9])
    lut.entries[5] = replace(lut.entries[5], name="liver")
    lab = labels_from_array(labels, affine=vol.affine, spacing=vol.spacing)
    path = write_labels(lab, str(tmp_path / "work.seg.nrrd"), lut=lut, like=vol, seeds=seeds)
    return vol, seeds, path


def _seeds_of(path, vol):
    return load_labels(str(path), like=vol).metadata.get("seeds")


def test_relabel_moves_merged_and_renumbered_seeds(work, tmp_path, capsys):
    vol, seeds, src = work
    out = tmp_path / "out.seg.nrrd"
    assert main(["relabel", str(src), "-o", str(out), "--map", "9:5"]) == 0
    expected = seeds.copy()
    expected[expected == 9] = 5
    assert np.array_equal(_seeds_of(out, vol), expected)
    out2 = tmp_path / "renumbered.seg.nrrd"
    assert main(["relabel", str(src), "-o", str(out2), "--map", "5:20"]) == 0
    expected = seeds.copy()
    expected[expected == 5] = 20
    back = _seeds_of(out2, vol)
    assert np.array_equal(back, expected)
    assert int((load_labels(str(out2), like=vol).original() == 20).sum()) == 128


def test_relabel_deleting_an_object_removes_its_seeds_and_says_so(work, tmp_path, capsys):
    vol, seeds, src = work
    out = tmp_path / "out.seg.nrrd"
    assert main(["relabel", str(src), "-o", str(out), "--map", "5:0"]) == 0
    text = capsys.readouterr().out
    assert "5 'liver' (128 voxels): deleted; its 2 seed voxels removed" in text
    expected = np.where(seeds == 5, 0, seeds)
    assert np.array_equal(_seeds_of(out, vol), expected)


def test_islands_gives_a_new_piece_its_seeds_and_drops_a_removed_objects(work, tmp_path, capsys):
    vol, seeds, src = work
    out = tmp_path / "out.seg.nrrd"
    assert main(["islands", str(src), "-o", str(out), "--min-voxels", "5"]) == 0
    text = capsys.readouterr().out
    assert "new: 10 'liver 2' (8 voxels)" in text
    assert "9 'label 9': 1 piece, largest 4 voxels; 1 piece under 5 voxels removed (4 voxels); " \
           "its 1 seed voxel removed" in text
    back = load_labels(str(out), like=vol)
    expected = seeds.copy()
    expected[12, 10, 8] = 10              # the small piece is object 10 now, and so are its seeds
    expected[16, 2, 3] = 0                # object 9 is gone, and so is its seed
    assert np.array_equal(back.metadata["seeds"], expected)
    assert back.original()[12, 10, 8] == 10


def test_an_output_that_cannot_hold_seeds_says_so_in_one_line(work, tmp_path, capsys):
    _, _, src = work
    for command in (["relabel", str(src), "-o", str(tmp_path / "a.nii.gz"), "--map", "9:5"],
                    ["islands", str(src), "-o", str(tmp_path / "b.nii.gz")]):
        assert main(command) == 0
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("tagcast: warning: ")
        assert "holds a seed layer (5 seed voxels: 2 for background, 2 for 5, 1 for 9)" in err[0]
        assert "written without them" in err[0]


def test_info_shows_the_seed_layer(work, capsys):
    _, _, src = work
    assert main(["info", str(src)]) == 0
    text = capsys.readouterr().out
    assert "seeds        5 seed voxels (the grow seed layer), for 3 targets" in text
    assert any(line.split() == ["5", "2", "liver"] for line in text.splitlines())
    assert any(line.split() == ["background", "2"] for line in text.splitlines())
    assert main(["info", str(src), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["seeds"] == {"voxels": 5, "targets": {"background": 2, "5": 2, "9": 1}}
    assert report["labels"] == {"5": 128, "9": 4}          # seeds are not objects


def test_info_of_a_segmentation_without_seeds_shows_none(work, tmp_path, capsys):
    vol, _, src = work
    plain = write_labels(load_labels(str(src), like=vol), str(tmp_path / "plain.seg.nrrd"), like=vol)
    assert main(["info", str(plain), "--json"]) == 0
    assert "seeds" not in json.loads(capsys.readouterr().out)


def test_info_describes_the_objects_when_the_seed_layer_is_broken(work, capsys):
    _, _, src = work
    raw = src.read_bytes()
    src.write_bytes(raw.replace(b"TagcastSeedsFor:9|", b"TagcastSeedsFor:-9|"))
    assert main(["info", str(src), "--json"]) == 0
    captured = capsys.readouterr()
    report = json.loads(captured.out)
    assert report["labels"] == {"5": 128, "9": 4} and "seeds" not in report
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tagcast: warning: its seed layer cannot be read: ")
    assert "TagcastSeedsFor -9" in err[0]
    out = src.with_name("out.seg.nrrd")              # a command that would drop them refuses
    assert main(["relabel", str(src), "-o", str(out), "--map", "9:5"]) == 2
    assert not out.exists()
