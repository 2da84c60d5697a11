"""A ``.seg.nrrd`` is decoded streamed (:mod:`tagcast.io.nrrd_stream`): the same labels, seeds
and segments bit for bit as through pynrrd's reader, the label map held once (pynrrd held the
decompressed payload twice, and a seed layer made the payload twice the label map), the seed
layer kept as its non-zero voxels, the IDs of an already compact map the decoded array itself;
written back a few slices at a time, the same bytes as the one-shot ``gzip.compress``."""

from __future__ import annotations

import gzip
import tracemalloc

import nrrd
import numpy as np
import pytest

from tagcast.errors import TagcastError
from tagcast.io import load_labels, nrrd_stream, seg_nrrd, write_labels
from tagcast.io.seg_nrrd import BACKGROUND_SEED, read, read_seeds
from tagcast.model.labels import labels_from_array
from tagcast.model.lut import LookupTable
from tagcast.model.volume import Volume

SHAPE = (40, 36, 24)


def _volume(shape=SHAPE):
    aff = np.diag([0.8, 0.9, 1.5, 1.0])
    return Volume(np.zeros(shape, np.int16), (0.8, 0.9, 1.5), aff, path="ct.nii")


def _labels(shape=SHAPE, values=(0, 1, 2, 3), seed=3):
    rng = np.random.default_rng(seed)
    lab = np.zeros(shape, np.int64)
    for v in values[1:]:            # blobs, not noise: compressible like real labels
        c = rng.integers(4, np.array(shape) - 4)
        x, y, z = np.ogrid[:shape[0], :shape[1], :shape[2]]
        lab[(x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2 < 40] = v
    vol = _volume(shape)
    return vol, labels_from_array(lab, affine=vol.affine, spacing=vol.spacing)


def _seeds(shape=SHAPE):
    seeds = np.zeros(shape, np.int16)
    seeds[3:6, 4, 5] = 1
    seeds[10, 10:14, 8] = 2
    seeds[0, 0, 0] = BACKGROUND_SEED
    seeds[-1, -1, -1] = BACKGROUND_SEED
    seeds[20, 20, 20] = seg_nrrd.cut_marker(3)
    return seeds


def _through_pynrrd(monkeypatch):
    monkeypatch.setattr(nrrd_stream, "streamable", lambda header, dtype: False)


def _files(tmp_path):
    """A viewer scene's .seg.nrrd (labels + seed layer), one without seeds (uint16 values), and
    a Slicer-style file of three layers, raw big-endian, with seeds sharing a layer."""
    vol, lab = _labels()
    with_seeds = write_labels(lab, str(tmp_path / "a.seg.nrrd"), like=vol, seeds=_seeds(),
                              lut=LookupTable.for_values([1, 2, 3], {1: "liver", 2: "Läsion"}))
    vol2, lab2 = _labels(values=(0, 7, 300, 1000), seed=5)
    plain = write_labels(lab2, str(tmp_path / "b.seg.nrrd"), like=vol2)
    layers = np.zeros((3,) + SHAPE, ">i2")
    layers[0, 2:10, 2:10, 2:10] = 1
    layers[1, 20:30, 5:9, 3:12] = 1
    layers[1, 30:33, 20:22, 1:3] = 2                 # layer 1: an object (1) and seeds (2)
    layers[2, 5, 5, 5:9] = 1                         # layer 2: seeds only
    header = {"space": "left-posterior-superior", "space directions": np.eye(3),
              "space origin": np.zeros(3), "kinds": ["list", "domain", "domain", "domain"],
              "encoding": "raw", "endian": "big"}
    segs = [("bone", 0, 1, ""), ("lesion", 1, 1, ""), ("lesion seeds", 1, 2, "TagcastSeedsFor:2|"),
            ("background seeds", 2, 1, "TagcastSeedsFor:background|")]
    for i, (name, layer, value, tags) in enumerate(segs):
        header.update({f"Segment{i}_ID": f"S{i}", f"Segment{i}_Name": name,
                       f"Segment{i}_Layer": str(layer), f"Segment{i}_LabelValue": str(value),
                       f"Segment{i}_Tags": tags or "|"})
    slicer = tmp_path / "c.seg.nrrd"
    nrrd.write(str(slicer), layers, header, custom_field_map={k: "string" for k in header
                                                             if k.startswith("Segment")})
    return [with_seeds, plain, slicer], vol


def _same_raw(a, b):
    assert a.data.dtype == b.data.dtype and a.data.shape == b.data.shape
    np.testing.assert_array_equal(a.data, b.data)
    np.testing.assert_array_equal(a.affine, b.affine)
    assert a.warnings == b.warnings
    ma, mb = dict(a.metadata), dict(b.metadata)
    sa, sb = ma.pop("seed_layer", None), mb.pop("seed_layer", None)
    assert (sa is None) == (sb is None)
    if sa is not None:
        assert sa.dtype == sb.dtype
        np.testing.assert_array_equal(sa, sb)
    la, lb = ma.pop("lut", None), mb.pop("lut", None)
    assert (la is None) == (lb is None)
    if la is not None:
        assert la.to_dict() == lb.to_dict()
    assert ma == mb


def test_streamed_reads_are_pynrrds_bit_for_bit(tmp_path, monkeypatch):
    files, vol = _files(tmp_path)
    streamed = [read(p) for p in files]
    seeds = [read_seeds(p) for p in files]
    loaded = [load_labels(str(p), like=vol) for p in files[:1]]
    _through_pynrrd(monkeypatch)
    for p, got, got_seeds in zip(files, streamed, seeds):
        _same_raw(got, read(p))
        ref = read_seeds(p)
        assert (got_seeds is None) == (ref is None)
        if ref is not None:
            np.testing.assert_array_equal(got_seeds[0], ref[0])
            np.testing.assert_array_equal(got_seeds[1], ref[1])
    ref = load_labels(str(files[0]), like=vol)
    np.testing.assert_array_equal(loaded[0].ids, ref.ids)
    np.testing.assert_array_equal(loaded[0].values, ref.values)
    np.testing.assert_array_equal(loaded[0].metadata["seeds"], ref.metadata["seeds"])
    # and they are what was saved: values, seeds, cut markers
    assert np.count_nonzero(loaded[0].metadata["seeds"]) == np.count_nonzero(_seeds())
    np.testing.assert_array_equal(loaded[0].metadata["seeds"], _seeds())


def test_the_slicer_file_reads_its_layers_and_seeds(tmp_path):
    files, _ = _files(tmp_path)
    raw = read(files[2])
    assert sorted(np.unique(raw.data).tolist()) == [0, 1, 2]     # bone, lesion; seeds left out
    seeds, _ = read_seeds(files[2])
    assert np.count_nonzero(seeds == 2) == 3 * 2 * 2 and np.count_nonzero(seeds == BACKGROUND_SEED) == 4


def _payload_file(tmp_path, shape=(128, 96, 64)):
    vol, lab = _labels(shape, values=(0, 1, 2, 3, 4))
    return write_labels(lab, str(tmp_path / "big.seg.nrrd"), like=vol, seeds=_seeds(shape)), shape


def test_the_label_map_is_held_once_while_reading(tmp_path, monkeypatch):
    """Traced allocations of the decode of a labels + seeds file (2 × 0.79 MB payload): the
    object layer and a few pieces; pynrrd's read held 2 × the payload (3.1 MB) before the
    object layer was copied out."""
    path, shape = _payload_file(tmp_path)
    monkeypatch.setattr(nrrd_stream, "CHUNK", 1 << 14)
    layer_bytes = int(np.prod(shape))
    with open(path, "rb") as fh:
        header = nrrd.read_header(fh)
        tracemalloc.start()
        got, _ = seg_nrrd.read_voxels(path, header, fh, [0], seeds_only=True)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    assert got.dense.shape == (1,) + shape and got.kept == [0] and list(got.sparse) == [1]
    assert got.sparse[1][0].size == np.count_nonzero(_seeds(shape))
    assert peak < layer_bytes + 12 * (1 << 14), peak


def test_compact_labels_of_a_seg_nrrd_are_the_decoded_array(tmp_path, monkeypatch):
    """No copy of the label map between the decode and the IDs when the file's values are
    already compact (0, 1, 2, …): the IDs share the decoded array's memory."""
    path, shape = _payload_file(tmp_path)
    decoded = []
    real = nrrd_stream.read_layers

    def keep(*a, **k):
        decoded.append(real(*a, **k))
        return decoded[-1]

    monkeypatch.setattr(nrrd_stream, "read_layers", keep)
    labels = load_labels(str(path), like=_volume(shape))
    assert len(decoded) == 1 and list(labels.values) == [0, 1, 2, 3, 4]
    assert np.shares_memory(labels.ids, decoded[0].dense)


def test_the_writer_gives_gzip_compress_bytes_a_few_slices_at_a_time(tmp_path, monkeypatch):
    path, shape = _payload_file(tmp_path)
    blob = path.read_bytes()
    head, payload = blob.split(b"\n\n", 1)
    raw = read(path)
    layers = [raw.data.astype(np.uint8), np.zeros(shape, np.uint8)]
    file_seeds, _ = read_seeds(path)
    for k, v in enumerate(sorted(set(np.unique(file_seeds).tolist()) - {0}), start=1):
        layers[1][file_seeds == v] = k
    old = gzip.compress(np.stack(layers).tobytes(order="F"), 6, mtime=0)
    assert payload == old
    monkeypatch.setattr(nrrd_stream, "CHUNK", 1 << 15)
    tracemalloc.start()
    with open(tmp_path / "w.bin", "wb") as fh:
        nrrd_stream.write_gzip_layers(fh, layers, np.uint8)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert (tmp_path / "w.bin").read_bytes() == old
    assert peak < 0.25 * 2 * int(np.prod(shape)), peak       # no copy of the payload


def test_a_cut_short_or_overlong_payload_is_refused(tmp_path):
    path, _ = _payload_file(tmp_path, (48, 40, 32))
    blob = path.read_bytes()
    head, payload = blob.split(b"\n\n", 1)
    cut = tmp_path / "cut.seg.nrrd"
    cut.write_bytes(head + b"\n\n" + payload[: len(payload) // 2])
    with pytest.raises(TagcastError, match="truncated"):
        read(cut)
    with pytest.raises(TagcastError, match="truncated"):
        read_seeds(cut)
    data = gzip.decompress(payload)
    longer = tmp_path / "long.seg.nrrd"
    longer.write_bytes(head + b"\n\n" + gzip.compress(data + b"\1\1", 6, mtime=0))
    with pytest.raises(TagcastError, match="truncated|fewer voxel bytes|does not equal"):
        read(longer)


def test_saving_a_compact_map_copies_no_label_map_and_syncs_before_the_rename(tmp_path,
                                                                             monkeypatch):
    """``write_labels`` of labels whose values are their IDs (0…4) writes the IDs as they are:
    traced allocations stay under 1.6 label maps — the seed layer's zeros (1, pages never
    touched but where seeds are: no RSS) and pieces — where they were 6 (the values[ids] copy,
    the seed layer, the stacked payload and its bytes: 2 each); the file is fsynced before it is
    renamed into place."""
    import os

    from tagcast import atomic

    vol, lab = _labels((128, 96, 64), values=(0, 1, 2, 3, 4))
    seeds = _seeds((128, 96, 64))
    monkeypatch.setattr(nrrd_stream, "CHUNK", 1 << 15)
    events = []
    real_fsync, real_replace = os.fsync, atomic.os.replace
    monkeypatch.setattr(seg_nrrd.os, "fsync", lambda fd: (events.append("fsync"), real_fsync(fd)))
    monkeypatch.setattr(atomic.os, "replace", lambda a, b: (events.append("rename"), real_replace(a, b)))
    write_labels(lab, str(tmp_path / "warm.seg.nrrd"), like=vol, seeds=seeds)   # imports, caches
    events.clear()
    tracemalloc.start()
    out = write_labels(lab, str(tmp_path / "w.seg.nrrd"), like=vol, seeds=seeds)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    # synced before the one rename (tagcast.atomic syncs the file and, after, its folder too)
    assert events.count("rename") == 1 and events.index("fsync") < events.index("rename")
    assert peak < 1.6 * lab.ids.nbytes, peak
    back = load_labels(str(out), like=vol)
    np.testing.assert_array_equal(back.original(), lab.original())
    np.testing.assert_array_equal(back.metadata["seeds"], seeds)
