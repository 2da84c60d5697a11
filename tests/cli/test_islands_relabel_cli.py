"""`tagcast islands` and `tagcast relabel`: the written files (values, voxel counts, names in a
.seg.nrrd), stdout, and bad input as one-line errors with exit status 2 and no output file."""

from pathlib import Path

import numpy as np
import pytest
from tagcast.cli.main import main

CT_SEG = Path("/work/shared/data/totalseg/example_seg.nii.gz")


def _nifti(path, data, spacing=(2.0, 2.0, 2.0)):
    import nibabel as nib

    nib.save(nib.Nifti1Image(data, np.diag(list(spacing) + [1.0])), str(path))
    return path


def _read(path):
    from tagcast import io as tio

    return tio.load_labels(str(path))


def _labels():
    lab = np.zeros((20, 20, 20), np.uint8)
    lab[1:6, 1:6, 1:6] = 5            # 125 voxels: the largest piece of 5
    lab[10:13, 10:13, 10:13] = 5      # 27
    lab[17, 17, 17] = 5               # 1
    lab[18, 18, 18] = 5               # touches the last one by a corner only
    lab[1:4, 14:18, 1:3] = 9          # 24, one piece
    return lab


def test_islands_splits_names_and_drops_small(tmp_path, capsys):
    src = _nifti(tmp_path / "lab.nii.gz", _labels())
    out = tmp_path / "out.seg.nrrd"
    assert main(["islands", str(src), "-o", str(out), "--min-voxels", "2",
                 "--connectivity", "6"]) == 0
    res = _read(out)
    data = res.original()
    counts = {int(v): int((data == v).sum()) for v in np.unique(data) if v}
    assert counts == {5: 125, 9: 24, 10: 27}             # 10 = above the file's maximum (9)
    lut = res.metadata["lut"]
    assert lut.entries[10].name == "label 5 piece 2"    # not "label 5 2", a doubled number
    text = capsys.readouterr().out
    assert "new: 10 'label 5 piece 2' (27 voxels)" in text and "2 pieces under 2 voxels removed" in text


def test_islands_26_connectivity_and_one_value(tmp_path):
    src = _nifti(tmp_path / "lab.nii.gz", _labels())
    out = tmp_path / "out.nii.gz"
    assert main(["islands", str(src), "-o", str(out), "--connectivity", "26", "--value", "5"]) == 0
    data = _read(out).original()
    counts = sorted(int((data == v).sum()) for v in np.unique(data) if v)
    assert counts == [2, 24, 27, 125]                     # the corner pair is one piece


def test_islands_takes_names_from_a_lut(tmp_path):
    src = _nifti(tmp_path / "lab.nii.gz", _labels())
    lut = tmp_path / "names.txt"
    lut.write_text("5 liver 255 0 0 255\n9 spleen 0 255 0 255\n")
    out = tmp_path / "out.seg.nrrd"
    assert main(["islands", str(src), "-o", str(out), "--lut", str(lut), "--min-voxels", "2"]) == 0
    names = {v: e.name for v, e in _read(out).metadata["lut"].entries.items()}
    assert names[5] == "liver" and names[10] == "liver 2" and names[9] == "spleen"


def test_relabel_merges_deletes_and_renumbers(tmp_path, capsys):
    src = _nifti(tmp_path / "lab.nii.gz", _labels())
    out = tmp_path / "out.nii.gz"
    assert main(["relabel", str(src), "-o", str(out), "--map", "9:5"]) == 0
    data = _read(out).original()
    assert set(np.unique(data)) == {0, 5} and (data == 5).sum() == 125 + 27 + 2 + 24
    assert "merged into 5" in capsys.readouterr().out
    out2 = tmp_path / "out2.seg.nrrd"
    assert main(["relabel", str(src), "-o", str(out2), "--map", "5:0,9:3"]) == 0
    res = _read(out2)
    data = res.original()
    assert set(np.unique(data)) == {0, 3} and (data == 3).sum() == 24
    assert res.metadata["lut"].entries[3].name == "label 9"


def test_relabel_swaps(tmp_path):
    src = _nifti(tmp_path / "lab.nii.gz", _labels())
    out = tmp_path / "out.nii.gz"
    assert main(["relabel", str(src), "-o", str(out), "--map", "5:9,9:5"]) == 0
    data = _read(out).original()
    assert (data == 9).sum() == 154 and (data == 5).sum() == 24


@pytest.mark.parametrize("argv,msg", [
    (["relabel", "{src}", "-o", "{out}", "--map", "7:1"], "label 7 does not occur in the file"),
    (["relabel", "{src}", "-o", "{out}", "--map", "5-1"], "expected OLD:NEW"),
    (["relabel", "{src}", "-o", "{out}", "--map", "0:5"], "0 is the background"),
    (["relabel", "{src}", "-o", "{out}", "--map", "5:1,5:2"], "twice"),
    (["islands", "{src}", "-o", "{out}", "--value", "4"], "--value 4: no such label"),
    (["islands", "{src}", "-o", "{out}", "--min-voxels", "-3"], "0 or more voxels"),
    (["islands", "{src}", "-o", "{out}", "--connectivity", "18"], "invalid choice"),
    (["islands", "{tmp}/missing.nii.gz", "-o", "{out}"], "missing.nii.gz"),
    (["islands", "{src}", "-o", "{tmp}/no/such/dir/out.nii.gz"], "does not exist"),
    (["islands", "{src}", "-o", "{tmp}/out.xyz"], "output format"),
    (["islands", "{src}", "-o", "{tmp}/out.png"], "PNG holds 2D labels only"),
    (["relabel", "{png}", "-o", "{tmp}/out.seg.nrrd", "--map", "3:1"], "written as PNG"),
])
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, argv, msg):
    src = _nifti(tmp_path / "lab.nii.gz", _labels())
    png = tmp_path / "lab2d.png"
    from PIL import Image

    Image.fromarray(_labels()[:, :, 3]).save(png)
    out = tmp_path / "out.nii.gz"
    argv = [a.format(src=src, out=out, tmp=tmp_path, png=png) for a in argv]
    try:
        rc = main(argv)
    except SystemExit as stop:   # argparse's own checks (choices, types) exit from the parser
        rc = stop.code
    assert rc == 2
    err = capsys.readouterr().err
    line = [ln for ln in err.splitlines() if ln.startswith("tagcast: error:")]
    assert len(line) == 1 and msg in line[0], err
    assert "Traceback" not in err
    assert not out.exists() and not list(tmp_path.glob("out*"))


def test_an_existing_output_needs_force(tmp_path, capsys):
    src = _nifti(tmp_path / "lab.nii.gz", _labels())
    out = tmp_path / "out.nii.gz"
    out.write_bytes(b"keep me")
    assert main(["islands", str(src), "-o", str(out)]) == 2
    assert "--force" in capsys.readouterr().err and out.read_bytes() == b"keep me"
    assert main(["islands", str(src), "-o", str(out), "--force"]) == 0
    # 5's pieces at the default 26 neighbours: 125, 27 and the corner-touching pair -> 5, 10, 11
    assert _read(out).original().max() == 11


def test_islands_on_2d_png_labels(tmp_path):
    from PIL import Image

    a = np.zeros((40, 40), np.uint8)
    a[2:10, 2:10] = 3
    a[20:25, 20:25] = 3
    a[30, 30] = 3
    Image.fromarray(a).save(tmp_path / "lab.png")
    out = tmp_path / "out.png"
    assert main(["islands", str(tmp_path / "lab.png"), "-o", str(out), "--min-voxels", "2"]) == 0
    b = np.array(Image.open(out))
    assert {int(v): int((b == v).sum()) for v in np.unique(b)} == {0: 1511, 3: 64, 4: 25}


@pytest.mark.skipif(not CT_SEG.exists(), reason="shared TotalSegmentator scans not present")
def test_islands_on_the_real_ct_labels(tmp_path, capsys):
    out = tmp_path / "ct_islands.nii.gz"
    assert main(["islands", str(CT_SEG), "-o", str(out), "--min-voxels", "50", "--lut", "totalseg"]) == 0
    src = _read(CT_SEG).original()
    res = _read(out).original()
    assert res.max() >= src.max()
    # every kept voxel keeps or inherits its object; only removed voxels become 0
    moved = (res != src) & (res != 0)
    assert (res[moved] > src.max()).all()
    assert ((src != 0) & (res == 0)).sum() < 0.05 * (src != 0).sum()


def test_islands_and_relabel_write_a_mask_folder_checked_before_the_work(tmp_path, capsys):
    src = _nifti(tmp_path / "lab.nii.gz", _labels())
    out = tmp_path / "masks"
    assert main(["islands", str(src), "-o", f"{out}/", "--min-voxels", "2",
                 "--connectivity", "6"]) == 0
    back = _read(f"{out}/")   # file names (spaces as _) and voxels survive, not the values
    names = {e.name: int((back.original() == v).sum())
             for v, e in back.metadata["lut"].entries.items()}
    assert names == {"label_5": 125, "label_9": 24, "label_5_piece_2": 27}, sorted(
        p.name for p in out.iterdir())
    capsys.readouterr()
    # an existing folder without the trailing / and a folder holding other files are refused
    # before the labels are read (a missing input would otherwise be the first error)
    missing = tmp_path / "absent.nii.gz"
    for cmd in (["islands", str(missing), "-o", str(out)],
                ["relabel", str(missing), "-o", str(out), "--map", "5:9"]):
        assert main(cmd) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("tagcast: error:") and "end the name" in err and "absent" not in err
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "readme.txt").write_text("keep me")
    assert main(["relabel", str(missing), "-o", f"{tmp_path / 'notes'}/", "--map", "5:9",
                 "--force"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("tagcast: error:") and "absent" not in err
    assert (tmp_path / "notes" / "readme.txt").read_text() == "keep me"
