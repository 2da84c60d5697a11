"""A ``.seg.nrrd`` with a seed layer is decompressed once when its labels are loaded: the seeds
come from the same decoded layers (a saved scene's open read the file twice, and compared every
layer voxel with every seed segment's value: 4.4 of 7 CPU s for a 512³ scene); seeds of many
objects and background in one layer come back voxel for voxel, as ``read_seeds`` gives them."""

import numpy as np

from tagcast.io import load_labels, write_labels
from tagcast.io.seg_nrrd import BACKGROUND_SEED, read_seeds
from tagcast.model.lut import LookupTable

from tests.io.test_seg_nrrd_seeds import _scene


def test_labels_with_seeds_are_read_once_and_the_seeds_are_all_there(tmp_path, monkeypatch):
    import nrrd

    from tagcast.io import nrrd_stream

    vol, lab, seeds = _scene(tmp_path)
    seeds[1:3, 1:3, 1:3] = 9                   # strokes, not only dots, of several targets
    seeds[15:17, 10:14, 2] = BACKGROUND_SEED
    seeds[6, 6, 4] = 5
    out = write_labels(lab, str(tmp_path / "w.seg.nrrd"), lut=LookupTable.for_values([5, 9]),
                       like=vol, seeds=seeds)
    reads = []

    def counted(name, real):
        def call(*a, **k):
            reads.append(name)
            return real(*a, **k)
        return call

    monkeypatch.setattr(nrrd, "read", counted("nrrd.read", nrrd.read))
    monkeypatch.setattr(nrrd_stream, "read_layers", counted("streamed", nrrd_stream.read_layers))
    back = load_labels(str(out), like=vol)
    assert reads == ["streamed"]                # the voxels decompressed once (streamed: SEGOPEN)
    np.testing.assert_array_equal(back.metadata["seeds"], seeds)
    np.testing.assert_array_equal(back.original(), lab.original())
    assert "seed_layer" not in back.metadata
    file_order, _ = read_seeds(out)             # the file's own order: the same seeds, counted
    assert np.count_nonzero(file_order) == np.count_nonzero(seeds)
    assert sorted(np.unique(file_order).tolist()) == [BACKGROUND_SEED, 0, 5, 9]
