"""A new user's wrong turns through the commands, each one line ``tagcast: error: …`` (what
file, what is wrong, what to do), exit status 2, no traceback and nothing written:

* a scan given where labels go (arguments swapped) — islands, relabel, render/view/convert
  ``--labels`` went on and made one "object" per intensity (stats and grow's --seeds refused it);
* labels on another grid than ``--image`` / IN: the message says what differs (the shape, the
  affine only when it differs — it printed two identical affines around a shape mismatch);
* a 3D result named ``.png``: segment and grow said so only after all the work;
* an output folder without write permission and an unreadable input (as root, through setpriv
  without CAP_DAC_OVERRIDE — the machine runs as root, so the last sweep could not check them)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from tagcast.cli.main import main

from tests.conftest import REPO


def _nifti(path, data, affine=None):
    import nibabel as nib

    nib.save(nib.Nifti1Image(data, np.eye(4) if affine is None else affine), str(path))
    return str(path)


@pytest.fixture
def files(tmp_path):
    rng = np.random.default_rng(0)
    img = (rng.normal(size=(20, 20, 10)) * 100).astype(np.int16)      # a noisy "scan"
    lab = np.zeros((20, 20, 10), np.uint8)
    lab[2:8, 2:8, 2:5] = 1
    lab[10:15, 10:15, 5:8] = 2
    seeds = np.zeros(lab.shape, np.uint8)
    seeds[3, 3, 3], seeds[12, 12, 6] = 1, 2
    other = np.zeros((18, 20, 10), np.uint8)
    other[2:5, 2:5, 2:5] = 1
    d = tmp_path / "in"
    d.mkdir()
    return {"img": _nifti(d / "img.nii.gz", img), "lab": _nifti(d / "lab.nii.gz", lab),
            "seeds": _nifti(d / "seeds.nii.gz", seeds), "other": _nifti(d / "other.nii.gz", other),
            "out": tmp_path / "out"}


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tagcast: error: ") and "Traceback" not in err, err
    return lines[0]


def _nothing_written(folder):
    assert not folder.exists() or not any(folder.iterdir()), list(folder.iterdir())


SWAPPED = {
    "islands": ["islands", "{img}", "-o", "{out}/x.nii.gz"],
    "relabel": ["relabel", "{img}", "-o", "{out}/x.nii.gz", "--map", "1:0"],
    "render": ["render", "{lab}", "--labels", "{img}", "-o", "{out}/x.png"],
    "view": ["view", "{lab}", "--labels", "{img}", "--frames", "1", "--screenshot", "{out}/x.png"],
    "convert": ["convert", "{lab}", "--labels", "{img}", "-o", "{out}/x.ome.zarr"],
}


@pytest.mark.parametrize("command", list(SWAPPED))
def test_a_scan_given_as_labels_is_refused(files, capsys, command):
    if command == "convert":
        pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
    files["out"].mkdir()
    argv = [a.format(**files) for a in SWAPPED[command]]
    assert main(argv) == 2
    line = _one_error_line(capsys)
    assert files["img"] in line and "looks like an image, not labels" in line
    assert ("give the scan as IN and the label file with --labels" in line if "--labels" in argv
            else "give a label file (a segmentation), not the scan" in line)
    _nothing_written(files["out"])


@pytest.mark.parametrize("argv", [
    ["stats", "{lab}", "--image", "{other}", "--csv", "{out}/s.csv"],
    ["render", "{img}", "--labels", "{other}", "-o", "{out}/x.png"],
])
def test_a_grid_mismatch_says_what_differs(files, capsys, argv):
    files["out"].mkdir()
    assert main([a.format(**files) for a in argv]) == 2
    line = _one_error_line(capsys)
    assert "labels grid does not match" in line
    labels, volume = ("20×20×10", "18×20×10") if argv[0] == "stats" else ("18×20×10", "20×20×10")
    assert f"labels shape {labels} vs volume shape {volume} (the same affine)" in line
    assert "affine [[" not in line                  # the same affine twice hid the shapes
    assert line.endswith("give the volume these labels were made on, or resample them onto its grid")
    _nothing_written(files["out"])


def test_an_affine_mismatch_names_both_affines(files, capsys):
    moved = np.eye(4)
    moved[0, 3] = 5.0
    lab = _nifti(files["out"].parent / "moved.nii.gz", np.asarray(
        __import__("nibabel").load(files["lab"]).dataobj), moved)
    assert main(["stats", lab, "--image", files["img"]]) == 2
    line = _one_error_line(capsys)
    assert "labels affine [[1, 0, 0, 5]" in line and "vs volume affine [[1, 0, 0, 0]" in line
    assert "shape" not in line


@pytest.mark.parametrize("argv", [
    ["segment", "{img}", "-o", "{out}/x.png"],
    ["grow", "{img}", "--seeds", "{seeds}", "-o", "{out}/x.png"],
])
def test_a_3d_result_named_png_is_refused_before_the_work(files, capsys, argv):
    files["out"].mkdir()
    assert main([a.format(**files) for a in argv]) == 2
    line = _one_error_line(capsys)           # one line: no "segment: preprocess done" before it
    assert "PNG holds 2D labels only; use .nii.gz, .nrrd or .seg.nrrd for 3D labels" in line
    _nothing_written(files["out"])


# ---- permissions: a non-root process, or root without CAP_DAC_OVERRIDE ----------------------
def _unprivileged(argv):
    """``argv`` as a process the file modes apply to (tests/unprivileged.py)."""
    from tests.unprivileged import unprivileged

    return unprivileged(argv)


def _run(argv):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    return subprocess.run(_unprivileged([sys.executable, "-m", "tagcast", *argv]), cwd=REPO,
                          capture_output=True, text=True, timeout=300, env=env)


NO_WRITE = {
    "render": ["render", "{img}", "-o", "{ro}/x.png"],
    "segment": ["segment", "{img}", "-o", "{ro}/x.nii.gz"],
    "grow": ["grow", "{img}", "--seeds", "{seeds}", "-o", "{ro}/x.nii.gz"],
    "islands": ["islands", "{lab}", "-o", "{ro}/x.seg.nrrd"],
    "relabel": ["relabel", "{lab}", "-o", "{ro}/x.nii.gz", "--map", "1:3"],
    "stats --csv": ["stats", "{lab}", "--csv", "{ro}/x.csv"],
    "view --stats": ["view", "{img}", "--frames", "1", "--stats", "{ro}/x.json"],
    "mask folder": ["islands", "{lab}", "-o", "{ro}/masks/"],
    # convert said "ro: cannot write there (permission denied)": no OUT named, no way out
    "convert": ["convert", "{img}", "-o", "{ro}/x.ome.zarr"],
    "view --screenshot": ["view", "{img}", "--frames", "1", "--screenshot", "{ro}/x.png"],
}


@pytest.mark.parametrize("command", list(NO_WRITE))
def test_an_output_folder_without_write_permission(files, command):
    ro = files["out"].parent / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        res = _run([a.format(ro=ro, **files) for a in NO_WRITE[command]])
        lines = res.stderr.strip().splitlines()
        assert res.returncode == 2 and len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
        assert lines[0].startswith(f"tagcast: error: {ro}/")
        assert "Permission denied" in lines[0] and "choose another folder" in lines[0]
        assert list(ro.iterdir()) == []
    finally:
        ro.chmod(0o755)


@pytest.mark.parametrize("argv", [["info", "{src}"], ["render", "{src}", "-o", "{out}/x.png"],
                                  ["stats", "{lab}", "--image", "{src}"]])
def test_an_unreadable_input(files, argv):
    src = files["out"].parent / "unreadable.nii.gz"
    shutil.copy(files["img"], src)
    src.chmod(0)
    files["out"].mkdir()
    res = _run([a.format(src=src, **files) for a in argv])
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    assert lines[0] == (f"tagcast: error: {src}: cannot read it: permission denied (check its owner "
                        "and mode, e.g. chmod u+r)")
    _nothing_written(files["out"])


@pytest.mark.parametrize("argv,nothing", [
    (["islands", "{empty}", "-o", "{out}/x.nii.gz"], "nothing to split"),
    (["relabel", "{empty}", "-o", "{out}/x.nii.gz", "--map", "1:2"], "nothing to relabel"),
    (["stats", "{empty}", "--csv", "{out}/x.csv"], "no statistics to give"),
])
def test_labels_with_no_object_are_said_not_copied(files, capsys, argv, nothing):
    """islands wrote a copy of an all-0 map with no line; relabel said '(present: )'."""
    files["out"].mkdir()
    empty = _nifti(files["out"].parent / "empty.nii.gz", np.zeros((6, 6, 6), np.uint8))
    assert main([a.format(empty=empty, **files) for a in argv]) == 2
    line = _one_error_line(capsys)
    assert line == f"tagcast: error: {empty}: the labels hold no object (every voxel is 0): {nothing}"
    _nothing_written(files["out"])


@pytest.mark.parametrize("name,text,said", [
    # an ITK-SNAP name whose line is neither format's: the ITK-SNAP layout is what it asks for
    ("bad.label", "1 abc def\n", "expected 'IDX R G B A VIS MSH \"LABEL\"' (ITK-SNAP label "
                                 "description), no quoted label name"),
    ("bad.txt", "hello world\n", "expected 'index name R G B A' (Slicer colour table), got 2 columns"),
    ("one.txt", "hello\n", "expected 'index name R G B A' (Slicer colour table), got 1 column"),
])
def test_a_garbage_lut_says_which_layout_it_expected(files, capsys, name, text, said):
    lut = files["out"].parent / name
    lut.write_text(text)
    assert main(["stats", files["lab"], "--lut", str(lut)]) == 2
    assert _one_error_line(capsys) == f"tagcast: error: {lut}: line 1: {said}"


def test_a_cut_json_lut_says_where(files, capsys):
    """A JSON LUT cut inside a string said "invalid JSON (Invalid control character at)"."""
    lut = files["out"].parent / "cut.json"
    lut.write_text('{"1": {"name": "liv\n')
    assert main(["stats", files["lab"], "--lut", str(lut)]) == 2
    assert _one_error_line(capsys) == (f"tagcast: error: {lut}: line 1: invalid JSON at column 20 "
                                       "(Invalid control character)")


def test_k_in_the_params_file_says_where_k_goes(files, capsys):
    params = files["out"].parent / "p.json"
    params.write_text('{"k": 3}')
    files["out"].mkdir()
    assert main(["segment", files["img"], "-o", str(files["out"] / "s.nii.gz"), "--params",
                 str(params)]) == 2
    line = _one_error_line(capsys)
    assert line.startswith(f"tagcast: error: {params}: unknown segmentation parameter(s): k (known: ")
    assert line.endswith("; k, the number of clusters, is not a parameter: give it as "
                         "segment(k=...) or --k")
    _nothing_written(files["out"])


def test_a_slicer_table_named_label_still_reads(files, capsys):
    lut = files["out"].parent / "slicer.label"
    lut.write_text("1 liver 255 0 0 255\n2 spleen 0 255 0 255\n")
    assert main(["stats", files["lab"], "--lut", str(lut), "--no-surface"]) == 0
    out = capsys.readouterr().out
    assert " liver " in out and " spleen " in out


def test_a_screenshot_not_named_png_is_refused(files, capsys):
    """`view --frames 1 --screenshot shot.jpg` wrote PNG bytes into shot.jpg (exit 0)."""
    files["out"].mkdir()
    shot = files["out"] / "shot.jpg"
    assert main(["view", files["img"], "--frames", "1", "--screenshot", str(shot)]) == 2
    assert _one_error_line(capsys) == (f"tagcast: error: {shot}: --screenshot saves a PNG; give a "
                                       "name ending in .png")
    _nothing_written(files["out"])


@pytest.mark.parametrize("argv,said", [
    (["segment", "{img}", "-o", ""], "-o/--output"),
    (["render", "{img}", "--labels", "", "-o", "{out}/x.png"], "--labels"),
    (["view", "{img}", "--frames", "1", "--screenshot", ""], "--screenshot"),   # was exit 0
    (["view", "{img}", "--frames", "1", "--stats", ""], "--stats"),
    (["stats", "{lab}", "--csv", ""], "--csv"),
    (["islands", "", "-o", "{out}/x.nii.gz"], "LABELS"),
])
def test_an_empty_file_name_is_said(files, capsys, argv, said):
    """`-o ""` (an unset shell variable) said "tagcast: error: : is a folder", and view took an
    empty --screenshot / --stats as not given (exit 0, nothing written)."""
    files["out"].mkdir()
    with pytest.raises(SystemExit) as exit_:
        main([a.format(**files) for a in argv])
    assert exit_.value.code == 2
    line = _one_error_line(capsys)
    assert line.startswith(f"tagcast: error: {said} is an empty name; give a file name (see 'tagcast ")
    _nothing_written(files["out"])


def test_convert_into_a_missing_folder_says_which(files, capsys):
    out = files["out"] / "deeper" / "x.ome.zarr"
    assert main(["convert", files["img"], "-o", str(out)]) == 2
    assert _one_error_line(capsys) == (f"tagcast: error: {out}: the folder {out.parent} does not "
                                       "exist; create it first")


@pytest.mark.parametrize("argv,said", [
    (["segment", "{img}", "-o", "{img}", "--force"], "OUT names an input (IN)"),
    (["segment", "{img}", "-o", "{out}/x.nii.gz", "--report", "{img}", "--force"],
     "--report names an input (IN)"),
    (["segment", "{img}", "-o", "{lab}", "--mask", "{lab}", "--force"], "OUT names an input (--mask)"),
    (["view", "{img}", "--frames", "1", "--stats", "{img}", "--force"], "--stats names an input (FILE)"),
    (["view", "{img}", "--labels", "{lab}", "--frames", "1", "--screenshot", "{lab}", "--force"],
     "--screenshot names an input (--labels)"),
    # islands/relabel rewrote their input in place (the original labels were gone)
    (["islands", "{lab}", "-o", "{lab}", "--force"], "OUT names an input (LABELS)"),
    (["relabel", "{lab}", "-o", "{lab}", "--map", "2:0", "--force"], "OUT names an input (LABELS)"),
    # a mask folder OUT is replaced whole: one holding the input lost it
    (["relabel", "{lab}", "-o", "{lab}/../", "--map", "2:0", "--force"], "OUT holds an input (LABELS"),
    (["islands", "{lab}", "-o", "{lab}/../", "--force"], "OUT holds an input (LABELS"),
    # grow refused only an OUT equal to an input: a mask folder OUT holding the seeds lost them
    (["grow", "{img}", "--seeds", "{lab}", "-o", "{lab}", "--force"], "OUT names an input (--seeds)"),
    (["grow", "{img}", "--seeds", "{lab}", "-o", "{lab}/../", "--force"], "OUT holds an input (IMAGE"),
])
def test_force_never_replaces_an_input(files, capsys, argv, said):
    """`view CT --frames 1 --stats CT --force` replaced the scan with the stats JSON, and
    `segment CT -o CT --force` (or --report CT) the scan with labels; grow and stats refused."""
    before = {k: open(files[k], "rb").read() for k in ("img", "lab")}
    files["out"].mkdir()
    assert main([a.format(**files) for a in argv]) == 2
    line = _one_error_line(capsys)
    assert said in line and line.endswith("(--force replaces earlier outputs, never an input)")
    assert {k: open(files[k], "rb").read() for k in ("img", "lab")} == before
    _nothing_written(files["out"])


def test_convert_never_replaces_its_own_store(files, capsys, tmp_path):
    """`convert X.ome.zarr -o X.ome.zarr --force` rebuilt X from level 0 and dropped its other
    levels; a store holding the --labels given is refused as well."""
    store = tmp_path / "x.ome.zarr"
    assert main(["convert", files["img"], "--labels", files["lab"], "-o", str(store),
                 "--levels", "2", "--chunks", "8"]) == 0
    capsys.readouterr()
    before = {p: p.read_bytes() for p in store.rglob("*") if p.is_file()}
    assert len(_level_folders(store)) == 2
    for argv, said in (([str(store)], "OUT names an input (IN)"),
                       ([files["img"], "--labels", str(store / "labels" / "labels")],
                        "OUT holds an input (--labels")):
        assert main(["convert", *argv, "-o", str(store), "--force"]) == 2
        line = _one_error_line(capsys)
        assert line.startswith(f"tagcast: error: {store}: {said}"), line
        assert {p: p.read_bytes() for p in store.rglob("*") if p.is_file()} == before
    assert sorted(os.listdir(tmp_path)) == ["in", "x.ome.zarr"]    # no temporary left


def test_convert_of_an_ome_zarr_keeps_its_levels(files, capsys, tmp_path):
    """Converting a 2-level store of a 20×20×10 volume gave 1 level (the default for that
    size): its pyramid was dropped.  An OME-Zarr IN keeps its own number; --levels still rules."""
    store, copy, one = (tmp_path / n for n in ("x.ome.zarr", "y.ome.zarr", "z.ome.zarr"))
    assert main(["convert", files["img"], "--labels", files["lab"], "-o", str(store),
                 "--levels", "2", "--chunks", "8"]) == 0
    assert main(["convert", str(store), "-o", str(copy), "--chunks", "8"]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == (
        f"wrote {copy}: 2 levels (20×20×10, 10×10×5), labels/labels with 2 label values")
    assert len(_level_folders(copy)) == 2 and (copy / "labels").is_dir()
    assert main(["convert", str(store), "-o", str(one), "--levels", "1", "--chunks", "8"]) == 0
    assert len(_level_folders(one)) == 1 and (one / "labels").is_dir()


def _level_folders(store):
    """The image levels' folders of an OME-Zarr store (ome-zarr names them s0, s1, … or 0, 1, …
    by version)."""
    return sorted(d.name for d in store.iterdir() if d.is_dir() and d.name != "labels")


def test_several_maps_add_up(files, capsys, tmp_path):
    """A second --map replaced the first without a word (argparse keeps the last)."""
    out = tmp_path / "r.nii.gz"
    assert main(["relabel", files["lab"], "-o", str(out), "--map", "1:3", "--map", "2:0"]) == 0
    import nibabel as nib

    assert sorted(np.unique(np.asarray(nib.load(str(out)).dataobj)).tolist()) == [0, 3]
    text = capsys.readouterr().out
    assert "1 'label 1' (108 voxels): now 3" in text and "2 'label 2' (75 voxels): deleted" in text
    assert main(["relabel", files["lab"], "-o", str(tmp_path / "s.nii.gz"), "--map", "1:3",
                 "--map", "1:0"]) == 2
    assert "--map maps 1 twice (1:3 and 1:0)" in _one_error_line(capsys)
