"""MetaImage (.mha / .mhd): headers as ITK writes them, geometry (LPS), compression, round trips."""

from __future__ import annotations

import zlib

import numpy as np
import pytest

from tagcast.cli.main import main
from tagcast.errors import TagcastError
from tagcast.io import load_labels, load_volume, write_labels, write_volume
from tagcast.model.labels import labels_from_array
from tagcast.model.volume import Volume

# What SimpleITK 2.5 writes for a 2×3×4 int16 image, spacing (0.5, 0.7, 2), origin (1, 2, 3)
# and direction rows (0 1 0 / -1 0 0 / 0 0 1): TransformMatrix lists index axis 0's direction
# first, (0, -1, 0) in LPS.
ITK_HEADER = """ObjectType = Image
NDims = 3
BinaryData = True
BinaryDataByteOrderMSB = False
CompressedData = {compressed}
TransformMatrix = 0 -1 0 1 0 0 0 0 1
Offset = 1 2 3
CenterOfRotation = 0 0 0
AnatomicalOrientation = PRI
ElementSpacing = 0.5 0.69999999999999996 2
DimSize = 2 3 4
ElementType = MET_SHORT
ElementDataFile = {data_file}
"""
VOXELS = np.arange(24, dtype="<i2")  # x fastest, as on disk


def _itk_file(tmp_path, *, compressed=False, detached=False, msb=False):
    payload = VOXELS.astype(">i2" if msb else "<i2").tobytes()
    if compressed:
        payload = zlib.compress(payload)
    header = ITK_HEADER.format(compressed="True" if compressed else "False",
                               data_file="img.raw" if detached else "LOCAL")
    if msb:
        header = header.replace("MSB = False", "MSB = True")
    if detached:
        (tmp_path / "img.raw").write_bytes(payload)
        path = tmp_path / "img.mhd"
        path.write_text(header)
    else:
        path = tmp_path / "img.mha"
        path.write_bytes(header.encode() + payload)
    return path


@pytest.mark.parametrize("compressed,detached,msb", [
    (False, False, False), (True, False, False), (False, True, False), (True, True, False),
    (False, False, True)])
def test_reads_itk_files_with_lps_geometry(tmp_path, compressed, detached, msb):
    vol = load_volume(_itk_file(tmp_path, compressed=compressed, detached=detached, msb=msb))
    # world position (RAS) of file voxel (i, j, k) = flip(LPS origin + Σ index·spacing·direction)
    expected_lps = np.array([1, 2, 3]) + 1 * 0.5 * np.array([0, -1, 0]) + 2 * 0.7 * np.array([1, 0, 0]) \
        + 3 * 2.0 * np.array([0, 0, 1])
    file_value = VOXELS.reshape((2, 3, 4), order="F")[1, 2, 3]
    hits = np.argwhere(vol.data == file_value)
    assert len(hits) == 1
    ras = vol.affine @ np.append(hits[0], 1.0)
    np.testing.assert_allclose(ras[:3], expected_lps * [-1, -1, 1], atol=1e-9)
    # index axis 0 runs towards LPS -y = anterior, axis 1 towards +x = left (ITK names it "PRI")
    assert vol.data.dtype == np.int16 and vol.source_orientation == "ALS"
    assert sorted(vol.spacing) == pytest.approx([0.5, 0.7, 2.0])


@pytest.mark.parametrize("suffix", ["mha", "mhd"])
def test_labels_and_volumes_round_trip(tmp_path, suffix):
    affine = np.array([[0.9, 0.1, 0, 5.0], [-0.1, 0.9, 0, -7.0], [0, 0, 2.0, 3.0], [0, 0, 0, 1]])
    rng = np.random.default_rng(1)
    arr = rng.choice([0, 3, 300, 40000], size=(6, 5, 4)).astype(np.int32)
    labels = labels_from_array(arr, affine=affine, spacing=(0.9, 0.9, 2.0))
    out = write_labels(labels, tmp_path / f"lab.{suffix}")
    back = load_labels(out)
    np.testing.assert_array_equal(back.original(), arr)
    np.testing.assert_allclose(back.affine, affine, atol=1e-9)
    assert back.metadata["format"] == "MetaImage"
    ct = Volume(data=rng.normal(size=(6, 5, 4)).astype(np.float32), spacing=(0.9, 0.9, 2.0),
                affine=affine, source_orientation="RAS", path=None)
    vol = load_volume(write_volume(ct, tmp_path / f"ct.{suffix}"))
    np.testing.assert_array_equal(vol.data, ct.data)
    if suffix == "mhd":
        assert (tmp_path / "lab.zraw").is_file() and "ElementDataFile = lab.zraw" in out.read_text()


def test_detached_writer_checks_both_files_before_writing(tmp_path):
    labels = labels_from_array(np.ones((2, 2, 2), np.uint8), affine=np.eye(4), spacing=(1, 1, 1))
    (tmp_path / "a.zraw").write_bytes(b"keep")
    with pytest.raises(TagcastError, match="a.zraw: already exists"):
        write_labels(labels, tmp_path / "a.mhd")
    assert not (tmp_path / "a.mhd").exists() and (tmp_path / "a.zraw").read_bytes() == b"keep"


@pytest.mark.parametrize("edit,message", [
    (("DimSize = 2 3 4", "DimSize = 2 3"), "DimSize = '2 3': need 3 numbers"),
    (("MET_SHORT", "MET_COMPLEX"), "ElementType 'MET_COMPLEX' is not supported"),
    (("NDims = 3", "NDims = 5"), "NDims = 5"),
    (("ElementDataFile = LOCAL", "ElementDataFile = LIST"), "one file per slice"),
    (("ElementDataFile = LOCAL\n", ""), "no 'ElementDataFile' line"),
    (("DimSize = 2 3 4", "DimSize = 20 3 4"), "truncated"),
    (("ElementSpacing = 0.5 0.69999999999999996 2", "ElementSpacing = 0.5 nan 2"), "need 3 numbers"),
])
def test_bad_headers_are_one_line_errors(tmp_path, capsys, edit, message):
    path = _itk_file(tmp_path)
    blob = path.read_bytes().replace(edit[0].encode(), edit[1].encode())
    path.write_bytes(blob)
    with pytest.raises(TagcastError, match=message):
        load_volume(path)
    assert main(["info", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tagcast: error: ") and err.count("\n") == 1


def test_missing_data_file_is_named(tmp_path):
    path = _itk_file(tmp_path, detached=True)
    (tmp_path / "img.raw").unlink()
    with pytest.raises(TagcastError, match="the data file img.raw it names is missing"):
        load_volume(path)


def test_truncated_compressed_data_is_named(tmp_path):
    path = _itk_file(tmp_path, compressed=True)
    blob = path.read_bytes()
    path.write_bytes(blob[:-12])          # the zlib stream cut short
    with pytest.raises(TagcastError, match="truncated"):
        load_volume(path)


def test_large_compressed_volume_inflates_in_chunks(tmp_path):
    """A volume bigger than one 4 MB input chunk reads back exactly (the chunked inflater)."""
    rng = np.random.default_rng(5)
    data = rng.integers(-1000, 3000, size=(160, 150, 120)).astype(np.int16)   # 5.8 MB
    ct = Volume(data=data, spacing=(1.0, 1.0, 1.0), affine=np.eye(4), source_orientation="RAS",
                path=None)
    back = load_volume(write_volume(ct, tmp_path / "big.mha"))
    np.testing.assert_array_equal(back.data, data)


def test_data_file_names_may_hold_spaces_but_slice_patterns_are_refused(tmp_path):
    path = _itk_file(tmp_path, detached=True)
    (tmp_path / "img.raw").rename(tmp_path / "my scan.raw")
    path.write_text(path.read_text().replace("ElementDataFile = img.raw", "ElementDataFile = my scan.raw"))
    assert load_volume(path).data.shape == (3, 2, 4)
    path.write_text(path.read_text().replace("my scan.raw", "slice%03d.raw 1 4 1"))
    with pytest.raises(TagcastError, match="one file per slice"):
        load_volume(path)
