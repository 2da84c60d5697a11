"""A cut-off or damaged compressed scan says so in words, as the uncompressed readers do
("truncated: the header says N bytes ..."), not as a Python exception: a truncated .nii.gz said
"(EOFError: Compressed file ended before the end-of-stream marker was reached)", a cut gzip
NRRD "(ValueError: buffer size must be a multiple of element size)" or "(NRRDError: Size of
the data does not equal the product of all the dimensions: 9216-8869=347)"."""

from __future__ import annotations

import nibabel as nib
import numpy as np
import pytest
from tagcast.cli.main import main



def _volume():
    return (np.random.default_rng(0).normal(size=(24, 24, 16)) * 100).astype(np.int16)


def _error_line(argv, capsys) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tagcast: error: "), err
    return err[0]


@pytest.mark.parametrize("command", ["info", "render"])
def test_a_truncated_nii_gz(tmp_path, capsys, command):
    full = tmp_path / "full.nii.gz"
    nib.save(nib.Nifti1Image(_volume(), np.eye(4)), str(full))
    cut = tmp_path / "cut.nii.gz"
    cut.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    argv = [command, str(cut)] + (["-o", str(tmp_path / "x.png")] if command == "render" else [])
    assert _error_line(argv, capsys) == (
        f"tagcast: error: {cut}: truncated: the compressed data stops before its end (an "
        "interrupted copy or download?); re-export or re-download the file")
    assert not (tmp_path / "x.png").exists()


def test_a_damaged_nii_gz(tmp_path, capsys):
    full = tmp_path / "full.nii.gz"
    nib.save(nib.Nifti1Image(_volume(), np.eye(4)), str(full))
    blob = full.read_bytes()
    bad = tmp_path / "bad.nii.gz"
    bad.write_bytes(blob[:200] + bytes(100) + blob[300:])
    line = _error_line(["info", str(bad)], capsys)
    assert line.startswith(f"tagcast: error: {bad}: the compressed data is damaged (zlib: ")
    assert line.endswith("); re-export or re-download the file")


@pytest.mark.parametrize("cut", [500, 2000, 6000])
def test_a_truncated_gzip_nrrd(tmp_path, capsys, cut):
    import nrrd

    full = tmp_path / "full.nrrd"
    nrrd.write(str(full), _volume(), {"encoding": "gzip"})
    short = tmp_path / "short.nrrd"
    short.write_bytes(full.read_bytes()[:-cut])
    for command in (["info", str(short)], ["render", str(short), "-o", str(tmp_path / "x.png")]):
        assert _error_line(command, capsys) == (
            f"tagcast: error: {short}: truncated: the file holds fewer voxel bytes than its "
            "header says; re-export or re-download the file")


def test_a_truncated_seg_nrrd_npy_and_tiff(tmp_path, capsys):
    import nrrd
    import tifffile

    files = {"l.seg.nrrd": lambda p: nrrd.write(str(p), (_volume() > 0).astype(np.uint8),
                                                 {"encoding": "gzip"}),
             "a.npy": lambda p: np.save(p, _volume()),
             "a.tif": lambda p: tifffile.imwrite(str(p), _volume())}
    for name, write in files.items():
        full, short = tmp_path / name, tmp_path / f"short-{name}"
        write(full)
        short.write_bytes(full.read_bytes()[: full.stat().st_size * 2 // 3])
        assert _error_line(["info", str(short)], capsys) == (
            f"tagcast: error: {short}: truncated: the file holds fewer voxel bytes than its header "
            "says; re-export or re-download the file"), name


def test_an_unreadable_png_says_an_image_file(tmp_path, capsys):
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(40))
    assert "cannot read this as an image file (" in _error_line(["info", str(bad)], capsys)
