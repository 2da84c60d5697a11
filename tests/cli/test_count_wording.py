"""Counts in the commands' lines read as English: "1 piece", "1 voxel", "1 object" — never
"1 pieces … (1 voxels)" (islands, relabel, grow, info, the seed-layer lines) — through the one
helper tagcast.wording.count."""

from __future__ import annotations

import re

import numpy as np
from tagcast.cli.main import main
from tagcast.wording import count, noun

# "1" followed by a plural noun the commands print
WRONG_ONE = re.compile(r"(?<![\d.,])1 (pieces|voxels|objects|values|targets|seed voxels|levels|"
                       r"label values|workers|blocks|pixels|background voxels)\b")


def _nifti(path, data):
    import nibabel as nib

    nib.save(nib.Nifti1Image(data, np.eye(4)), str(path))
    return str(path)


def _labels():
    lab = np.zeros((12, 12, 12), np.uint8)
    lab[1:4, 1:4, 1:4] = 5          # 27 voxels
    lab[9, 9, 9] = 5                # a 1-voxel second piece of 5
    lab[6, 1, 1] = 3                # object 3: one piece of 1 voxel
    lab[1:3, 8:10, 1:3] = 7         # 8
    lab[8:10, 1:3, 8:10] = 7        # 8: a second piece of 7, kept
    return lab


def test_helper_singular_and_plural():
    assert count(1, "voxel") == "1 voxel" and count(0, "voxel") == "0 voxels"
    assert count(np.int64(1), "piece") == "1 piece" and count(2, "piece") == "2 pieces"
    assert count(1, "class", "classes") == "1 class" and noun(3, "class", "classes") == "classes"
    assert count(1, "voxel", spec="5d") == "    1 voxel" and count(1234, "voxel", spec=",") == "1,234 voxels"


def test_islands_lines_say_one_piece_and_one_voxel(tmp_path, capsys):
    src = _nifti(tmp_path / "lab.nii.gz", _labels())
    assert main(["islands", src, "-o", str(tmp_path / "out.nii.gz"), "--min-voxels", "2",
                 "--connectivity", "6"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "3 'label 3': 1 piece, largest 1 voxel; 1 piece under 2 voxels removed (1 voxel)" in lines
    assert "5 'label 5': 2 pieces, largest 27 voxels; 1 piece under 2 voxels removed (1 voxel)" in lines
    assert "7 'label 7': 2 pieces, largest 8 voxels; new: 8 'label 7 piece 2' (8 voxels)" in lines
    assert not any(WRONG_ONE.search(line) for line in lines), lines


def test_islands_min_voxels_one_reads_under_1_voxel(tmp_path, capsys):
    lab = np.zeros((6, 6, 6), np.uint8)
    lab[1, 1, 1] = 4
    src = _nifti(tmp_path / "lab.nii.gz", lab)
    # no piece is under 1 voxel: the line has no "removed" part
    assert main(["islands", src, "-o", str(tmp_path / "out.nii.gz"), "--min-voxels", "1"]) == 0
    assert capsys.readouterr().out.splitlines()[0] == "4 'label 4': 1 piece, largest 1 voxel"


def test_relabel_grow_and_info_say_one_voxel_one_object(tmp_path, capsys):
    src = _nifti(tmp_path / "lab.nii.gz", _labels())
    assert main(["relabel", src, "-o", str(tmp_path / "r.nii.gz"), "--map", "3:0"]) == 0
    out = capsys.readouterr().out
    assert "3 'label 3' (1 voxel): deleted" in out and not WRONG_ONE.search(out)

    img = np.zeros((10, 10, 10), np.int16)
    img[:, :, 5:] = 100
    seeds = np.zeros(img.shape, np.uint8)
    seeds[2, 2, 2] = 3
    seeds[2, 2, 8] = 9
    out_path = tmp_path / "g.nii.gz"
    assert main(["grow", _nifti(tmp_path / "img.nii.gz", img), "--seeds",
                 _nifti(tmp_path / "seeds.nii.gz", seeds), "-o", str(out_path),
                 "--background", "9"]) == 0
    out = capsys.readouterr().out
    assert "1 object grown" in out and not WRONG_ONE.search(out)

    one = np.zeros((6, 6, 6), np.uint8)
    one[2, 2, 2] = 1
    assert main(["info", _nifti(tmp_path / "one.nii.gz", one), "--labels"]) == 0
    out = capsys.readouterr().out
    assert "labels       1 value (file values), 215 background voxels" in out
    assert not WRONG_ONE.search(out), out


def test_seed_layer_lines_say_one_seed_voxel():
    from tagcast.cli.seed_layer import describe

    assert describe({5: 1}) == "1 seed voxel: 1 for 5"
    assert describe({5: 1, -1: 2}).startswith("3 seed voxels: ")
