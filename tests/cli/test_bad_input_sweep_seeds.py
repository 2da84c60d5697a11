"""The bad-input sweep of this session's grow additions (BADIN): a viewer ``.seg.nrrd`` as
``--seeds`` whose seed layer is damaged, ``--method auto`` / ``sobel-watershed`` on odd input,
``SeedGrower``'s new options, scene manifests with a malformed hash and ``tagcast stats`` on
objects without voxels.  Each wrong turn is one line ``tagcast: error: …`` (what file, what is
wrong, what to do), exit 2, nothing written; each case here failed that before its fix."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from tagcast.cli.main import main

from tests.cli.test_bad_input_sweep import _one_error_line, files  # noqa: F401 (fixture)
from tests.cli.test_grow_seeds_from_a_viewer_segmentation import viewer_segmentation
from tests.cli.test_scene_pair import saved  # noqa: F401 (fixture)


def _damaged(seg, name, header=None, layers=None):
    """A copy of the viewer segmentation ``seg`` with header fields replaced / its layers
    changed by ``layers(data)``."""
    import nrrd

    data, h = nrrd.read(str(seg), index_order="F")
    h = copy.deepcopy(h)
    h.update(header or {})
    if layers is not None:
        data = layers(data.copy())
    out = seg.parent / name
    nrrd.write(str(out), data, h, index_order="F")
    return out


# the viewer segmentation's segments: 0 the object (layer 0, value 1), 1 background seeds,
# 2 seeds for 1, 3 seeds for 2 (all three in layer 1, values 1, 2, 3)
DAMAGED_SEED_LAYERS = {
    # OverflowError -> 'internal error (…); rerun with --debug and report it', exit 1
    "a target beyond 64 bits": ({"Segment2_Tags": "TagcastSeedsFor:99999999999999999999999|"},
                                "does not fit a 64-bit integer; the header is corrupt"),
    # two seed segments on one value: the seeds for 1 silently grew object 2 (exit 0)
    "two seed segments on one value": ({"Segment3_LabelValue": "2"},
                                       "seed segments share label value 2 in layer 1"),
    # a seed segment on the object's own voxels: every object voxel a seed (exit 0)
    "a seed segment on the object's voxels": ({"Segment2_Layer": "0", "Segment2_LabelValue": "1"},
                                              "has the label value 1 of object Segment0"),
    # said what was wrong but not what to do
    "a seed segment in a missing layer": ({"Segment3_Layer": "5"},
                                          "fix its Segment3_Layer or remove the segment"),
}


@pytest.mark.parametrize("case", list(DAMAGED_SEED_LAYERS))
def test_a_damaged_seed_layer_is_refused(tmp_path, capsys, case):
    header, said = DAMAGED_SEED_LAYERS[case]
    image, _, seg = viewer_segmentation(tmp_path)
    bad = _damaged(seg, "bad.seg.nrrd", header)
    out = tmp_path / "out" / "grown.nii.gz"
    out.parent.mkdir()
    assert main(["grow", str(image), "--seeds", str(bad), "-o", str(out)]) == 2
    line = _one_error_line(capsys)
    assert str(bad) in line and said in line, line
    assert not any(out.parent.iterdir())
    assert main(["info", str(bad)]) == 0          # info still describes the file
    assert said in capsys.readouterr().err


def test_an_empty_seed_layer_says_so(tmp_path, capsys):
    """A viewer segmentation whose seed layer has no voxel said 'the seeds file has no painted
    voxels (all 0)' — its objects have thousands — after a note 'growing those seeds' (2 lines)."""
    image, _, seg = viewer_segmentation(tmp_path)

    def no_seeds(data):
        data[1] = 0
        return data

    bad = _damaged(seg, "bad.seg.nrrd", layers=no_seeds)
    assert main(["grow", str(image), "--seeds", str(bad), "-o", str(tmp_path / "g.nii.gz")]) == 2
    line = _one_error_line(capsys)
    assert line == (f"tagcast: error: {bad}: its seed layer (the viewer's grow seeds) is empty: "
                    "paint seeds in the viewer and save again, or give a label file whose values "
                    "are the seeds")
    assert not (tmp_path / "g.nii.gz").exists()


def test_a_seed_layer_of_background_seeds_only_is_one_line(tmp_path, capsys):
    """The note 'growing those seeds' came before the refusal: two lines for one error."""
    image, _, seg = viewer_segmentation(tmp_path)

    def background_only(data):
        data[1][data[1] != 1] = 0        # layer value 1: the background seeds' segment
        return data

    bad = _damaged(seg, "bad.seg.nrrd", layers=background_only)
    assert main(["grow", str(image), "--seeds", str(bad), "-o", str(tmp_path / "g.nii.gz")]) == 2
    assert "seeds hold only the background value -1" in _one_error_line(capsys)


@pytest.mark.parametrize("method", ["auto", "sobel-watershed", "adaptive"])
def test_a_mask_that_excludes_every_seed_names_the_mask(files, capsys, method):
    """Said as 'seeds.nii.gz: no seeds inside the mask (or outside the kept labels)': the mask
    not named, nothing on what to do."""
    import nibabel as nib

    mask = np.zeros((20, 20, 10), np.uint8)
    mask[16:, :, :] = 1                   # the fixture's seeds are at x = 3 and x = 12
    path = str(files["out"].parent / "in" / "mask.nii.gz")
    nib.save(nib.Nifti1Image(mask, np.eye(4)), path)
    files["out"].mkdir()
    argv = ["grow", files["img"], "--seeds", files["seeds"], "--mask", path,
            "-o", str(files["out"] / "g.nii.gz"), "--method", method]
    assert main(argv) == 2
    assert _one_error_line(capsys) == (
        f"tagcast: error: {path}: none of the object seeds in {files['seeds']} lies inside this "
        "mask; give a mask that covers the seeds, or paint seeds inside it")
    assert not any(files["out"].iterdir())


@pytest.mark.parametrize("command", ["grow", "info"])
def test_finite_values_beyond_float32_are_not_called_infinite(files, capsys, command):
    """A float64 scan of finite 1e300-scale values said 'the data contains an infinite value
    (first found at voxel [0, 0, 0] …)': the file has none; the float32 cast made them."""
    import nibabel as nib

    path = str(files["out"].parent / "in" / "huge.nii.gz")
    nib.save(nib.Nifti1Image(np.full((20, 20, 10), 1e300), np.eye(4)), path)
    files["out"].mkdir()
    argv = {"grow": ["grow", path, "--seeds", files["seeds"], "-o", str(files["out"] / "g.nii.gz")],
            "info": ["info", path]}[command]
    assert main(argv) == 2
    assert _one_error_line(capsys) == (
        f"tagcast: error: {path}: the values reach 1e+300, beyond the float32 range tagcast works "
        "in (±3.4e38); rescale the data (e.g. divide it by a power of ten) and save again")
    assert not any(files["out"].iterdir())


def _manifest_hash(folder, value=None):
    import json

    manifest = folder / "s.tagcast.json"
    info = json.loads(manifest.read_text())
    if value is not None:
        info["segmentation_sha256"] = value(info["segmentation_sha256"])
        manifest.write_text(json.dumps(info))
    return manifest


@pytest.mark.parametrize("bad", ["abc", "", "g" * 64])
def test_a_malformed_manifest_hash_is_said_as_such(saved, capsys, bad):
    """A manifest whose segmentation_sha256 is not a digest at all said 'the scene's
    segmentation s.seg.nrrd is not the one this manifest was saved with (its SHA-256 differs:
    it was replaced after the save)' — nothing was replaced."""
    folder, _ = saved
    manifest = _manifest_hash(folder, lambda _: bad)
    assert main(["view", str(manifest), "--frames", "1", "--screenshot",
                 str(folder / "x.png")]) == 2
    assert _one_error_line(capsys) == (
        f"tagcast: error: {manifest}: \"segmentation_sha256\" must be 64 hex digits, got {bad!r}; "
        "save the scene again from the viewer (File tab, Save scene)")
    assert not (folder / "x.png").exists()


def test_a_manifest_hash_in_capitals_still_opens(saved):
    """Hex digits are hex digits: an upper-case digest (a manifest edited or written by another
    tool) was refused as 'replaced after the save'."""
    from tagcast.scene_file import open_scene_file

    folder, _ = saved
    manifest = _manifest_hash(folder, str.upper)
    opened, _ = open_scene_file(manifest)
    assert sorted(np.unique(opened.labels.original()).tolist()) == [0, 3, 7]


EMPTY_SEGMENT = {"Segment4_ID": "empty", "Segment4_Name": "empty organ", "Segment4_LabelValue": "5",
                 "Segment4_Layer": "0", "Segment4_Extent": "0 -1 0 -1 0 -1", "Segment4_Tags": "|",
                 "Segment4_Color": "1 0 0"}


@pytest.mark.parametrize("all_empty", [False, True])
def test_stats_lists_objects_without_voxels(tmp_path, capsys, all_empty):
    """An empty segment (Slicer keeps them; tagcast loads them as objects) was left out of the
    table and the CSV; with every object empty the table was a bare header, exit 0."""
    image, _, seg = viewer_segmentation(tmp_path)
    header = dict(EMPTY_SEGMENT, **({"Segment0_Extent": "0 -1 0 -1 0 -1"} if all_empty else {}))

    def objects_gone(data):
        data[0] = 0
        return data

    labels = _damaged(seg, "with_empty.seg.nrrd", header, objects_gone if all_empty else None)
    csv = tmp_path / "s.csv"
    assert main(["stats", str(labels), "--image", str(image), "--csv", str(csv)]) == 0
    table = capsys.readouterr().out.splitlines()
    assert table[2].split() == ["5", "empty", "organ", "0", "0", "0"]
    assert (table[1].split()[3] == "0") == all_empty
    assert csv.read_text().splitlines()[2] == "5,empty organ,0,0,,,,,0"


def test_seed_voxels_of_a_value_no_segment_names_are_refused(tmp_path, capsys):
    """Seed-layer voxels of a value no segment names were dropped without a word: the seeds
    for object 1 gone, object 2 grown over its square, exit 0."""
    image, _, seg = viewer_segmentation(tmp_path)

    def renamed(data):
        data[1][data[1] == 2] = 9          # 2: the 'seeds for 1' segment's value
        return data

    bad = _damaged(seg, "bad.seg.nrrd", layers=renamed)
    out = tmp_path / "g.nii.gz"
    assert main(["grow", str(image), "--seeds", str(bad), "-o", str(out)]) == 2
    assert _one_error_line(capsys) == (
        f"tagcast: error: --seeds: {bad}: the seed layer (layer 1) has 1 voxel of value 9 that no "
        "segment names; the file is damaged: save the seeds again from the viewer, or name the "
        "value in a segment")
    assert not out.exists()


@pytest.mark.parametrize("method", ["auto", "sobel-watershed", "adaptive"])
def test_a_constant_image_is_refused(files, capsys, method):
    """On an image of one value the tagcast methods gave one seed 3995 of 4000 voxels and the
    other 5 (sobel-watershed: a split by distance), exit 0: nothing in the image decides."""
    import nibabel as nib

    path = str(files["out"].parent / "in" / "flat.nii.gz")
    nib.save(nib.Nifti1Image(np.full((20, 20, 10), 7, np.int16), np.eye(4)), path)
    files["out"].mkdir()
    assert main(["grow", path, "--seeds", files["seeds"], "-o", str(files["out"] / "g.nii.gz"),
                 "--method", method]) == 2
    assert _one_error_line(capsys) == (
        f"tagcast: error: {path}: every voxel is 7: a grow follows the image's edges and this one "
        "has none; give the scan the seeds were painted on")
    assert not any(files["out"].iterdir())
