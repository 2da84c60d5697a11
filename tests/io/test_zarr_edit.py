"""Writing a box of labels into an OME-Zarr label image (io.zarr_edit): with the true voxel
counts the levels equal what ``tagcast convert`` writes from the edited labels, level for level
(odd edges included); only the box and the coarse blocks it touches change; values the file's
dtype cannot hold are refused before a byte is written; the seed rows of a box are replaced and
the others kept."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.errors import TagcastError  # noqa: E402
from tagcast.io import zarr_edit  # noqa: E402
from tagcast.io.zarr_io import LevelReader, write_ome_zarr  # noqa: E402
from tagcast.model.labels import labels_from_array  # noqa: E402
from tagcast.model.volume import Volume  # noqa: E402

SHAPE = (45, 37, 29)          # odd on every axis: the ceil-halving edge blocks
AFF = np.diag([0.7, 0.7, 1.5, 1.0])


def _labels():
    rng = np.random.default_rng(3)
    lab = np.zeros(SHAPE, np.uint8)
    lab[5:30, 4:25, 3:20] = 1
    lab[20:44, 10:36, 10:28] = 2
    lab[rng.random(SHAPE) < 0.01] = 5                      # scattered, rare
    return lab


def _write(folder, lab):
    vol = Volume(np.zeros(SHAPE, np.int16), (0.7, 0.7, 1.5), AFF, path="x.nii")
    write_ome_zarr(folder, vol, labels_from_array(lab, affine=AFF, spacing=(0.7, 0.7, 1.5)),
                   chunks=8, n_levels=4)
    return folder / "labels" / "labels"


def _levels(path):
    out = []
    for L in range(4):
        r = LevelReader(path, level=L)
        out.append(r.read(tuple(slice(0, n) for n in r.shape)))
    return out



def ngff04_image_on_zarr_v2(folder):
    """An NGFF 0.4 image on zarr v2 at ``folder``: three int16 levels of 32³, 16³, 8³ (all 100),
    2 mm per level step; returns ``folder``."""
    import zarr

    g = zarr.open_group(str(folder), mode="w", zarr_format=2)
    for i, n in enumerate((32, 16, 8)):
        a = g.create_array(str(i), shape=(n, n, n), dtype=np.int16, chunks=(8, 8, 8))
        a[...] = 100
    g.attrs["multiscales"] = [{"version": "0.4", "axes": [
        {"name": n, "type": "space", "unit": "millimeter"} for n in "zyx"], "datasets": [
        {"path": str(i), "coordinateTransformations": [{"type": "scale", "scale": [2.0 ** i] * 3}]}
        for i in range(3)]}]
    return folder

def test_with_true_counts_the_levels_equal_a_fresh_conversion_of_the_edited_labels(tmp_path):
    lab = _labels()
    path = _write(tmp_path / "a.ome.zarr", lab)
    box = (slice(31, 45), slice(3, 20), slice(17, 29))          # reaches the odd far edges
    edited = lab.copy()
    edited[box][2:9, 2:12, 1:8] = 7                              # a new object
    edited[box][::3] = 0                                         # erased planes
    counts = zarr_edit.value_counts(edited)                      # exact: as convert counts
    written = zarr_edit.write_label_box(path, box, edited[box], counts)
    assert written[0] == box and len(written) == 4
    fresh = _levels(_write(tmp_path / "b.ome.zarr", edited))
    for L, (got, want) in enumerate(zip(_levels(path), fresh)):
        assert np.array_equal(got, want), f"level {L}"


def test_only_the_box_and_the_coarse_blocks_it_touches_change(tmp_path):
    lab = _labels()
    path = _write(tmp_path / "a.ome.zarr", lab)
    before = _levels(path)
    box = (slice(8, 16), slice(8, 16), slice(8, 16))
    new = np.full((8, 8, 8), 9, np.uint8)
    written = zarr_edit.write_label_box(path, box, new, {0: 10 ** 6, 1: 10 ** 5, 2: 10 ** 5, 9: 512})
    assert [tuple((s.start, s.stop) for s in b) for b in written] == [
        ((8, 16),) * 3, ((4, 8),) * 3, ((2, 4),) * 3, ((1, 2),) * 3]
    for got, old, b in zip(_levels(path), before, written):
        outside = np.ones(got.shape, bool)
        outside[b] = False
        assert np.array_equal(got[outside], old[outside])
        assert (got[b] == 9).all()                                # the rarest wins its blocks


def test_a_value_the_file_cannot_hold_is_refused_before_writing(tmp_path):
    lab = _labels()
    path = _write(tmp_path / "a.ome.zarr", lab)
    before = _levels(path)
    with pytest.raises(TagcastError, match="object value 300 does not fit the label image's uint8"):
        zarr_edit.write_label_box(path, (slice(0, 2),) * 3, np.full((2, 2, 2), 300, np.uint16), {})
    assert all(np.array_equal(a, b) for a, b in zip(_levels(path), before))


def test_rank_table_follows_the_pyramid_rule_on_file_values():
    values = np.array([0, 3, 4, 9])
    rank = zarr_edit.rank_table(values, {0: 100, 3: 50, 4: 5, 9: 50})
    assert rank.tolist() == [0, 1, 3, 2]       # most voxels lowest; a tie goes to the smaller value
    assert zarr_edit.priority_counts({3: 80, 4: 8}, {3: 10}, {3: 2, 4: 6}) == {3: 72, 4: 14}


def test_seed_rows_of_a_box_are_replaced_and_the_others_kept(tmp_path):
    path = _write(tmp_path / "a.ome.zarr", _labels())
    assert zarr_edit.read_seeds(path, (slice(0, 10),) * 3) is None
    a = np.zeros((10, 10, 10), np.int32)
    a[1, 2, 3], a[4, 4, 4] = 2, -1
    assert zarr_edit.write_seeds(path, (slice(0, 10),) * 3, a) == 2
    b = np.zeros((5, 5, 5), np.int32)
    b[0, 0, 0] = 7
    assert zarr_edit.write_seeds(path, (slice(20, 25),) * 3, b) == 3
    assert np.array_equal(zarr_edit.read_seeds(path, (slice(0, 10),) * 3), a)
    c = np.zeros((10, 10, 10), np.int32)
    c[9, 9, 9] = 2
    assert zarr_edit.write_seeds(path, (slice(0, 10),) * 3, c) == 2   # the box's old seeds go
    assert np.array_equal(zarr_edit.read_seeds(path, (slice(0, 10),) * 3), c)
    assert zarr_edit.read_seeds(path, (slice(20, 25),) * 3)[0, 0, 0] == 7


def test_a_label_image_is_added_to_an_ngff_04_image_on_zarr_v2_in_its_own_version(tmp_path):
    import zarr

    from tagcast.io.zarr_io import labels_path, open_image

    folder = ngff04_image_on_zarr_v2(tmp_path / "v2.zarr")
    path = zarr_edit.create_label_image(folder)
    assert labels_path(folder) == path
    group = zarr.open_group(str(folder / "labels"), mode="r")
    assert group.metadata.zarr_format == 2 and dict(group.attrs).get("labels") == ["labels"]
    assert "multiscales" in dict(zarr.open_group(str(path), mode="r").attrs)     # 0.4: top level
    box = (slice(4, 12), slice(0, 8), slice(30, 32))
    zarr_edit.write_label_box(path, box, np.full((8, 8, 2), 3, np.uint16), {3: 128})
    got = LevelReader(path, level=0).read((slice(0, 32),) * 3)
    assert (got[box] == 3).all() and got.sum() == 3 * 128
    assert LevelReader(path, level=2).read((slice(2, 3), slice(0, 1), slice(7, 8)))[0, 0, 0] == 3
    assert open_image(path)[1]["levels"][0]["shape"] == (32, 32, 32)


def test_the_seed_rows_record_their_codes_and_first_codes_are_converted(tmp_path):
    import zarr

    from tagcast.io.seed_codes import CODES, cut_marker

    path = _write(tmp_path / "a.ome.zarr", _labels())
    a = np.zeros((4, 4, 4), np.int32)
    a[1, 1, 1], a[2, 2, 2] = 2, int(cut_marker(2))
    zarr_edit.write_seeds(path, (slice(0, 4),) * 3, a)
    arr = zarr.open_group(str(path), mode="r+")[zarr_edit.SEEDS_ARRAY]
    assert dict(arr.attrs)["tagcast"] == {"seed_codes": CODES}
    assert np.array_equal(zarr_edit.read_seeds(path, (slice(0, 4),) * 3), a)
    arr[1, 3] = -3                                           # the first codes' "cut from 2"
    arr.attrs["tagcast"] = {"seed_codes": 1}
    assert zarr_edit.read_seeds(path, (slice(0, 4),) * 3)[2, 2, 2] == cut_marker(2)
    arr.attrs["tagcast"] = {"seed_codes": 99}
    with pytest.raises(TagcastError, match="seed codes 99"):
        zarr_edit.read_seeds(path, (slice(0, 4),) * 3)


def test_a_label_image_is_made_whole_and_an_unlisted_leftover_is_replaced_or_refused(tmp_path):
    """Made under a temporary name and renamed onto labels/NAME, then listed: a crash of an older
    tagcast between making and listing left labels/labels unlisted, and the next write-back
    failed on its existing arrays.  Such a leftover without chunks is replaced; one holding data
    is refused in one line; no temporary is left beside it."""
    from tagcast.io.zarr_io import labels_path

    folder = tmp_path / "bare.ome.zarr"
    vol = Volume(np.zeros(SHAPE, np.int16), (0.7, 0.7, 1.5), AFF, path="x.nii")
    write_ome_zarr(folder, vol, None, chunks=8, n_levels=2)
    path = zarr_edit.create_label_image(folder)
    import json

    meta = folder / "labels" / "zarr.json"
    listed = json.loads(meta.read_text())
    listed["attributes"]["ome"]["labels"] = []              # the crash: made, not listed
    meta.write_text(json.dumps(listed))
    assert labels_path(folder) is None and path.is_dir()
    again = zarr_edit.create_label_image(folder)
    assert again == path and labels_path(folder) == path
    assert [p.name for p in (folder / "labels").iterdir() if p.name.startswith(".tagcast")] == []
    zarr_edit.write_label_box(path, (slice(0, 8),) * 3, np.full((8, 8, 8), 2, np.uint16), {2: 512})
    meta.write_text(json.dumps(listed))                     # unlisted again, now with chunks
    with pytest.raises(TagcastError, match=r"labels exists under labels/ but the image does not "
                                           r"list it \(it holds 2 files\); move it away") as err:
        zarr_edit.create_label_image(folder)
    assert "\n" not in str(err.value)
    assert LevelReader(path, level=0).read((slice(0, 8),) * 3).min() == 2      # kept
