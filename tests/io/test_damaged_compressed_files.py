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
            f"tagcast: error: {short}: truncated: the compressed voxel data holds fewer bytes "
            "than the header's sizes say; re-export or re-download the file")
