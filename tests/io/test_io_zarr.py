"""OME-Zarr / zarr reading: round trip through tagcast's writer, NGFF 0.4 on zarr v2, plain
arrays, labels/ discovery, and bad input (missing chunks, axes, inconsistent levels)."""

from __future__ import annotations

import numpy as np
import pytest

zarr = pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.errors import TagcastError  # noqa: E402
from tagcast.io import load_labels, load_volume  # noqa: E402
from tagcast.io.zarr_io import labels_path, level_count, write_ome_zarr  # noqa: E402
from tagcast.model.labels import labels_from_array  # noqa: E402
from tagcast.model.lut import LookupTable, LutEntry  # noqa: E402
from tagcast.model.volume import Volume  # noqa: E402


def _scene(shape=(36, 28, 20)):
    rng = np.random.default_rng(7)
    data = rng.integers(-1000, 1500, size=shape).astype(np.int16)
    lab = np.zeros(shape, np.uint16)
    lab[4:20, 5:15, 3:12] = 300
    lab[22:30, :, 8] = 7                    # one voxel thick
    aff = np.diag([0.5, 0.7, 2.0, 1.0])
    aff[:3, 3] = [-30.0, 10.0, 4.0]
    vol = Volume(data, (0.5, 0.7, 2.0), aff, path="ct.nii")
    labels = labels_from_array(lab, affine=aff, spacing=(0.5, 0.7, 2.0))
    return vol, labels, lab


def test_round_trip_same_data_geometry_and_label_names(tmp_path):
    vol, labels, lab = _scene()
    lut = LookupTable()
    lut.set_entry(LutEntry(300, "liver", (1.0, 0.0, 0.0, 1.0)))
    lut.set_entry(LutEntry(7, "vessel", (0.0, 0.0, 1.0, 1.0)))
    out = tmp_path / "a.ome.zarr"
    write_ome_zarr(out, vol, labels, lut=lut, chunks=16)
    back = load_volume(out)
    assert np.array_equal(back.data, vol.data)
    assert np.allclose(back.affine, vol.affine) and back.spacing == pytest.approx(vol.spacing)
    assert back.metadata["zarr_labels"] == ["labels"]
    lp = labels_path(out)
    assert lp == out / "labels" / "labels"
    lb = load_labels(lp, like=back)
    assert np.array_equal(lb.original(), lab)
    table = LookupTable.for_labels(lb)
    assert table.entries[300].name == "liver" and table.entries[7].name == "vessel"
    assert table.entries[7].rgba == pytest.approx((0.0, 0.0, 1.0, 1.0))
    shapes = level_count(out)
    assert shapes[0] == (36, 28, 20) and shapes[1] == (18, 14, 10)
    coarse = load_labels(lp, level=1)
    assert set(np.unique(coarse.original())) == {0, 7, 300}   # the thin vessel survives
    assert np.allclose(load_volume(out, level=1).affine[:3, 3], vol.affine[:3, 3] + [0.25, 0.35, 1.0])


def _ngff04(folder, data_zyx, *, axes="default", datasets=None, chunks=(8, 8, 8)):
    g = zarr.open_group(str(folder), mode="w", zarr_format=2)
    levels = [data_zyx] if datasets is None else datasets
    for i, arr in enumerate(levels):
        a = g.create_array(str(i), shape=arr.shape, dtype=arr.dtype, chunks=chunks)
        a[...] = arr
    if axes == "default":
        axes = [{"name": n, "type": "space", "unit": "micrometer"} for n in "zyx"]
    ms = {"version": "0.4", "datasets": [
        {"path": str(i), "coordinateTransformations": [{"type": "scale", "scale": [4.0 * 2 ** i, 2.0 * 2 ** i, 1.0 * 2 ** i]}]}
        for i in range(len(levels))]}
    if axes is not None:
        ms["axes"] = axes
    g.attrs["multiscales"] = [ms]
    return g


def test_ngff_04_on_zarr_v2_reads_with_scales_in_mm(tmp_path):
    zyx = np.arange(6 * 10 * 12, dtype=np.uint16).reshape(6, 10, 12)
    _ngff04(tmp_path / "b.zarr", zyx)
    vol = load_volume(tmp_path / "b.zarr")
    assert vol.data.shape == (12, 10, 6)
    assert np.array_equal(vol.data, zyx.transpose(2, 1, 0))
    assert vol.spacing == pytest.approx((0.001, 0.002, 0.004))      # micrometres → mm
    assert any("no anatomical orientation" in w for w in vol.metadata["warnings"])


def test_plain_zarr_array_is_zyx_with_a_warning(tmp_path):
    zyx = np.arange(4 * 5 * 6, dtype=np.float32).reshape(4, 5, 6)
    zarr.save_array(str(tmp_path / "p.zarr"), zyx)
    vol = load_volume(tmp_path / "p.zarr")
    assert np.array_equal(vol.data, zyx.transpose(2, 1, 0))
    assert any("plain zarr array" in w for w in vol.metadata["warnings"])


def test_missing_chunks_warn(tmp_path):
    zyx = np.full((16, 16, 16), 5, np.int16)
    _ngff04(tmp_path / "m.zarr", zyx)
    for chunk in (tmp_path / "m.zarr" / "0").glob("0.*"):    # chunks (0, *, *) gone
        chunk.unlink()
    vol = load_volume(tmp_path / "m.zarr")
    assert any("4 of 8 chunks are absent" in w for w in vol.metadata["warnings"])
    assert (vol.data == 0).sum() == 8 * 16 * 16


def test_missing_axes_warn_and_wrong_axes_fail(tmp_path):
    zyx = np.zeros((4, 5, 6), np.uint8)
    _ngff04(tmp_path / "n.zarr", zyx, axes=None)
    vol = load_volume(tmp_path / "n.zarr")
    assert vol.data.shape == (6, 5, 4)
    assert any("no 'axes'" in w for w in vol.metadata["warnings"])
    _ngff04(tmp_path / "w.zarr", zyx, axes=[{"name": n, "type": "space"} for n in ("z", "y", "q")])
    with pytest.raises(TagcastError, match="no spatial axis x"):
        load_volume(tmp_path / "w.zarr")
    _ngff04(tmp_path / "k.zarr", zyx, axes=[{"name": n} for n in ("y", "x")])
    with pytest.raises(TagcastError, match="names 2 axes"):
        load_volume(tmp_path / "k.zarr")


def test_levels_of_inconsistent_shape_fail_cleanly(tmp_path):
    a = np.zeros((8, 8, 8), np.uint8)
    _ngff04(tmp_path / "i.zarr", a, datasets=[a, np.zeros((8, 3, 4), np.uint8)])
    with pytest.raises(TagcastError, match="levels of inconsistent shape: level 1"):
        load_volume(tmp_path / "i.zarr")


def test_a_group_without_multiscales_fails_cleanly(tmp_path):
    g = zarr.open_group(str(tmp_path / "g.zarr"), mode="w")
    g.create_array("x", shape=(2, 2, 2), dtype="u1")
    with pytest.raises(TagcastError, match="no OME-Zarr 'multiscales'"):
        load_volume(tmp_path / "g.zarr")
    with pytest.raises(TagcastError, match="level 3 does not exist"):
        write_ome_zarr(tmp_path / "ok.ome.zarr", *_scene()[:2], chunks=16)
        load_volume(tmp_path / "ok.ome.zarr", level=3)


def test_without_the_extra_the_error_says_how_to_install(tmp_path, monkeypatch):
    import builtins

    zyx = np.zeros((4, 5, 6), np.uint8)
    _ngff04(tmp_path / "x.zarr", zyx)
    real = builtins.__import__

    def no_zarr(name, *args, **kw):
        if name == "zarr" or name.startswith("zarr."):
            raise ImportError("no zarr")
        return real(name, *args, **kw)

    monkeypatch.setattr(builtins, "__import__", no_zarr)
    with pytest.raises(TagcastError, match=r"pip install 'tagcast\[zarr\]'"):
        load_volume(tmp_path / "x.zarr")


def test_oblique_geometry_survives_the_round_trip(tmp_path):
    vol, labels, _ = _scene()
    c, s = np.cos(0.3), np.sin(0.3)
    rot = np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    vol.affine = rot @ vol.affine
    write_ome_zarr(tmp_path / "o.ome.zarr", vol, None, chunks=8, n_levels=1)
    back = load_volume(tmp_path / "o.ome.zarr")
    assert np.allclose(back.affine, vol.affine)
    assert not any("no anatomical orientation" in w for w in back.metadata["warnings"])


# ---- blocks for the viewer's refinement, and big levels read without holding them in RAM ------
def test_level_reader_blocks_are_the_level_read_whole(tmp_path):
    from tagcast.io.zarr_io import LevelReader

    vol, labels, lab = _scene((40, 28, 20))
    out = tmp_path / "r.ome.zarr"
    write_ome_zarr(out, vol, labels, chunks=16, n_levels=2)
    for level in (0, 1):
        whole = load_volume(out, level=level)
        reader = LevelReader(out, level=level)
        assert reader.shape == whole.data.shape
        # the writer's 16³ chunks, or (ome-zarr 0.12) clipped to a smaller level's extent
        assert all(c == 16 or c == n for c, n in zip(reader.chunks, reader.shape)), reader.chunks
        assert np.allclose(reader.affine, whole.affine)
        region = (slice(3, 19), slice(0, 11), slice(5, 9))
        assert np.array_equal(reader.read(region), whole.data[region])
        assert reader.blocks_read == 1
    lr = LevelReader(out / "labels" / "labels", level=0)
    assert np.array_equal(lr.read((slice(0, 40), slice(0, 28), slice(0, 20))), lab)
    with pytest.raises(TagcastError, match="level 2 does not exist"):
        LevelReader(out, level=2)


def test_level_reader_warns_about_absent_chunks(tmp_path):
    from tagcast.io.zarr_io import LevelReader

    _ngff04(tmp_path / "m.zarr", np.full((16, 16, 16), 5, np.int16))
    for chunk in (tmp_path / "m.zarr" / "0").glob("0.*"):
        chunk.unlink()
    reader = LevelReader(tmp_path / "m.zarr")
    assert any("4 of 8 chunks are absent" in w for w in reader.warnings)
    assert (reader.read((slice(0, 16),) * 3) == 0).sum() == 8 * 16 * 16


def test_a_corrupt_chunk_is_a_clean_error_when_read_by_blocks(tmp_path):
    from tagcast.io.zarr_io import LevelReader

    _ngff04(tmp_path / "c.zarr", np.full((16, 16, 16), 5, np.int16))
    next((tmp_path / "c.zarr" / "0").glob("1.*")).write_bytes(b"not a chunk")
    reader = LevelReader(tmp_path / "c.zarr")
    assert np.array_equal(reader.read((slice(0, 8), slice(0, 8), slice(0, 8))), np.full((8, 8, 8), 5))
    with pytest.raises(TagcastError, match="a chunk is corrupt"):
        reader.read((slice(0, 16),) * 3)


def test_a_big_level_is_read_into_a_mapped_scratch_file(tmp_path, monkeypatch):
    from tagcast.io import zarr_io
    from tagcast.model.volume import file_mapping

    vol, labels, lab = _scene((36, 28, 20))
    out = tmp_path / "s.ome.zarr"
    write_ome_zarr(out, vol, labels, chunks=8)
    in_ram = load_volume(out)
    in_ram_labels = load_labels(out / "labels" / "labels", like=in_ram)
    assert file_mapping(in_ram.data) is None
    monkeypatch.setattr(zarr_io, "SPILL_BYTES", 1000)
    mapped = load_volume(out)
    assert file_mapping(mapped.data) is not None            # a map, not an array in RAM
    assert np.array_equal(mapped.data, in_ram.data) and np.allclose(mapped.affine, in_ram.affine)
    mapped_labels = load_labels(out / "labels" / "labels", like=mapped)
    assert np.array_equal(mapped_labels.original(), in_ram_labels.original())
    mapped.data[0, 0, 0] += 1                                 # copy-on-write: the file is not touched
    assert np.array_equal(load_volume(out).data, in_ram.data)
