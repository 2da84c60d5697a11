"""Grow seeds saved with the segmentation: a ``.seg.nrrd`` keeps the seed layer as a second
layer of tagged seed segments; tagcast reads it back as seeds (not objects), Slicer's reader
sees ordinary segments, and the viewer's Save / open carry them."""

import numpy as np
import pytest
from tagcast.io import load_labels, load_volume, write_labels
from tagcast.io.seg_nrrd import BACKGROUND_SEED, read_seeds
from tagcast.model.labels import labels_from_array
from tagcast.model.lut import LookupTable


def _scene(tmp_path):
    from tagcast.io.nifti import write as write_nifti

    rng = np.random.default_rng(0)
    img = rng.normal(100, 10, (20, 16, 12)).astype(np.int16)
    affine = np.diag([-2.0, -2.0, 3.0, 1.0])           # stored LPS, as scanners write it
    path = tmp_path / "ct.nii.gz"
    write_nifti(img, affine, path)
    vol = load_volume(str(path))
    labels = np.zeros(vol.data.shape, np.uint8)
    labels[2:8, 3:9, 2:6] = 5
    labels[10:15, 4:10, 5:9] = 9
    lab = labels_from_array(labels, affine=vol.affine, spacing=vol.spacing)
    seeds = np.zeros(vol.data.shape, np.int32)
    seeds[4, 5, 3] = 5
    seeds[12, 6, 7] = 9
    seeds[18, 1, 1] = BACKGROUND_SEED
    seeds[3, 4, 3] = BACKGROUND_SEED                     # a background seed inside object 5
    return vol, lab, seeds


def test_seeds_round_trip_on_the_volumes_grid_and_stay_out_of_the_objects(tmp_path):
    vol, lab, seeds = _scene(tmp_path)
    lut = LookupTable.for_values([5, 9])
    out = write_labels(lab, str(tmp_path / "work.seg.nrrd"), lut=lut, like=vol, seeds=seeds)
    back = load_labels(str(out), like=vol)
    assert np.array_equal(back.original(), lab.original())           # seeds are not objects
    assert sorted(int(v) for v in back.values) == [0, 5, 9]
    assert np.array_equal(back.metadata["seeds"], seeds)


def test_slicer_reads_the_seeds_as_segments_of_a_second_layer(tmp_path):
    slicerio = pytest.importorskip("slicerio")
    vol, lab, seeds = _scene(tmp_path)
    out = write_labels(lab, str(tmp_path / "work.seg.nrrd"), like=vol, seeds=seeds)
    seg = slicerio.read_segmentation(str(out))
    names = sorted(s["name"] for s in seg["segments"])
    assert "background seeds" in names and "label 5 seeds" in names and len(names) == 5
    assert seg["voxels"].ndim == 4 and seg["voxels"].shape[0] == 2


def test_without_seeds_the_file_stays_one_layer_and_reads_no_seeds(tmp_path):
    vol, lab, _ = _scene(tmp_path)
    out = write_labels(lab, str(tmp_path / "plain.seg.nrrd"), like=vol)
    assert read_seeds(out) is None
    assert "seeds" not in load_labels(str(out), like=vol).metadata


def test_a_seed_tag_for_no_object_is_refused_by_name(tmp_path):
    # 'TagcastSeedsFor:-5' was read as seeds of an object -5 (grown as one)
    from tagcast.errors import TagcastError

    vol, lab, seeds = _scene(tmp_path)
    out = write_labels(lab, str(tmp_path / "work.seg.nrrd"), like=vol, seeds=seeds)
    raw = out.read_bytes()
    assert raw.count(b"TagcastSeedsFor:5|") == 1
    out.write_bytes(raw.replace(b"TagcastSeedsFor:5|", b"TagcastSeedsFor:-5|"))
    with pytest.raises(TagcastError, match=r"TagcastSeedsFor -5: .*object's label value \(1 or more\) "
                                           "or 'background'") as info:
        load_labels(str(out), like=vol)
    assert str(out) in str(info.value)


def test_the_viewer_saves_its_seeds_and_opening_the_file_brings_them_back(tmp_path):
    from tagcast.model.state import ViewerState
    from tagcast.viewer.actions import files, scene
    from tagcast.viewer.editor import state as es
    from tests.viewer.opening import open_file

    vol, lab, seeds = _scene(tmp_path)
    st = ViewerState()
    scene.load_scene(st, vol, lab)
    es.editor(st).seeds = seeds.copy()
    path = tmp_path / "saved.seg.nrrd"
    files.save_labels_file(st, str(path))
    other = ViewerState()
    scene.load_scene(other, vol)
    open_file(other, path, "labels")             # the File tab's loader, as a user opens it
    assert np.array_equal(es.editor(other).seeds, seeds)
    assert np.array_equal(other.labels.original(), lab.original())
