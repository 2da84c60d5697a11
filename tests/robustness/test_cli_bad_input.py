"""The bad-input sweep of every ``tagcast`` command (ROBUST2, session 10): a hostile-but-ordinary
user's files and paths, each through every slot that takes them.

* every command that reads an image, and every option that reads labels, seeds or a mask, fed
  a missing, empty, truncated, non-image or unknown-format file, an empty folder, a 4D scan;
  labels on another grid (another shape, or the same shape with other voxel sizes), non-integer
  or 4D labels wherever a grid is given;
* every output option fed a folder (with and without --force), a missing folder, a path under a
  file, an unknown extension, an empty name, an input of the command (--force);
* options that conflict or are out of range, and the same file named for two roles.

Each must exit 2 with one line ``tagcast: error: …`` that names the file or the option, no
traceback, nothing written under the case's output folder and its inputs unchanged.  The
commands run in-process (``tagcast.cli.main.main``), each on its own copy of the inputs.

``test_an_interrupted_write_leaves_no_output`` stops every command's every output in its
atomic write (Ctrl+C after the data reached the temporary, before the rename) and checks that
no output and no temporary is left: every output path goes through :mod:`tagcast.atomic`.
"""

from __future__ import annotations

import gzip
import shutil
from pathlib import Path

import nibabel as nib
import numpy as np
import pytest
from PIL import Image
from tagcast.cli.main import main


#: the bad files' names: each error line names the file it is about
NAMES = {"missing": "missing.nii.gz", "empty": "empty.nii.gz", "trunc": "truncated.nii.gz",
         "truncraw": "truncated.nii", "text": "notes.nii.gz", "textnrrd": "junk.nrrd",
         "unknown": "scan.xyz", "emptydir": "emptydir", "other": "other_grid.nii.gz",
         "shifted": "shifted.nii.gz", "floatlab": "float_labels.nii.gz", "lab4d": "lab4d.nii.gz",
         "img4d": "img4d.nii.gz", "flipped": "flipped_x.nii.gz", "lab2d": "labels_2d.png",
         "textpng": "notes.png"}


def _nii(path: Path, data, affine=None) -> Path:
    nib.save(nib.Nifti1Image(data, np.eye(4) if affine is None else affine), str(path))
    return path


def make_files(d: Path) -> None:
    """A scan, its labels and seeds, and the bad files (names in :data:`NAMES`) in folder ``d``."""
    d.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    img = (rng.normal(size=(20, 20, 10)) * 10).astype(np.int16)
    img[10:] += 200
    lab = np.zeros(img.shape, np.uint8)
    lab[2:8, 2:8, 2:5] = 1
    lab[12:18, 12:18, 5:8] = 2
    seeds = np.zeros(img.shape, np.uint8)
    seeds[3, 3, 3], seeds[14, 14, 6] = 1, 2
    whole = _nii(d / "img.nii.gz", img).read_bytes()
    _nii(d / "lab.nii.gz", lab)
    _nii(d / "seeds.nii.gz", seeds)
    _nii(d / "zeros.nii.gz", np.zeros(img.shape, np.uint8))
    _nii(d / NAMES["other"], lab[:-2])                                # another shape
    _nii(d / NAMES["shifted"], lab, np.diag([2.0, 1, 1, 1]))          # the same shape, 2 mm in x
    _nii(d / NAMES["flipped"], lab, np.diag([-1.0, 1, 1, 1]))         # x runs the other way
    Image.fromarray(lab[:, :, 3]).save(d / NAMES["lab2d"])             # one slice, as a PNG
    (d / NAMES["textpng"]).write_text("not a picture\n")
    _nii(d / NAMES["floatlab"], lab.astype(np.float32) + 0.5)
    _nii(d / NAMES["img4d"], np.stack([img, img], -1))
    _nii(d / NAMES["lab4d"], np.stack([lab, lab], -1))
    (d / NAMES["empty"]).write_bytes(b"")
    (d / NAMES["trunc"]).write_bytes(whole[: len(whole) // 2])
    (d / NAMES["truncraw"]).write_bytes(gzip.decompress(whole)[: 352 + 100])  # header + a little
    (d / NAMES["text"]).write_text("these are my notes, not a scan\n")
    (d / NAMES["textnrrd"]).write_bytes(rng.integers(0, 256, 300, dtype=np.uint8).tobytes())
    (d / NAMES["unknown"]).write_bytes(b"\0" * 64)
    (d / NAMES["emptydir"]).mkdir()
    (d / "outdir").mkdir()


# commands that read an image; {X} is the bad file; {O} a fresh output folder
IMAGE_SLOTS = {
    "info IN": ["info", "{X}"],
    "render IN": ["render", "{X}", "--labels", "{lab}", "-o", "{O}/r.png"],
    "segment IN": ["segment", "{X}", "-o", "{O}/s.nii.gz"],
    "grow IMAGE": ["grow", "{X}", "--seeds", "{seeds}", "-o", "{O}/g.nii.gz"],
    "convert IN": ["convert", "{X}", "-o", "{O}/c.ome.zarr"],
    "stats --image": ["stats", "{lab}", "--image", "{X}", "--csv", "{O}/s.csv"],
    "view IN": ["view", "{X}", "--frames", "1", "--screenshot", "{O}/v.png"],
}
LABEL_SLOTS = {
    "render --labels": ["render", "{img}", "--labels", "{X}", "-o", "{O}/r.png"],
    "grow --seeds": ["grow", "{img}", "--seeds", "{X}", "-o", "{O}/g.nii.gz"],
    "grow --labels": ["grow", "{img}", "--seeds", "{seeds}", "--labels", "{X}", "-o", "{O}/g.nii.gz"],
    "grow --mask": ["grow", "{img}", "--seeds", "{seeds}", "--mask", "{X}", "-o", "{O}/g.nii.gz"],
    "segment --mask": ["segment", "{img}", "--mask", "{X}", "-o", "{O}/s.nii.gz"],
    "islands LABELS": ["islands", "{X}", "-o", "{O}/i.nii.gz"],
    "relabel LABELS": ["relabel", "{X}", "-o", "{O}/r.nii.gz", "--map", "1:3"],
    "convert --labels": ["convert", "{img}", "--labels", "{X}", "-o", "{O}/c.ome.zarr"],
    "stats LABELS": ["stats", "{X}", "--csv", "{O}/s.csv"],
    "stats LABELS --image": ["stats", "{X}", "--image", "{img}", "--csv", "{O}/s.csv"],
    "view --labels": ["view", "{img}", "--labels", "{X}", "--frames", "1", "--screenshot", "{O}/v.png"],
}
BAD_FILES = ["missing", "empty", "trunc", "truncraw", "text", "textnrrd", "textpng", "unknown",
             "emptydir"]
BAD_LABELS = ["other", "shifted", "flipped", "lab2d", "floatlab", "lab4d"]
BAD_IMAGES = ["img4d"]

# commands that write; {Y} is the bad output path
OUTPUT_SLOTS = {
    "render -o": ["render", "{img}", "--labels", "{lab}", "-o", "{Y}"],
    "segment -o": ["segment", "{img}", "-o", "{Y}"],
    "segment --report": ["segment", "{img}", "-o", "{O}/s.nii.gz", "--report", "{Y}"],
    "grow -o": ["grow", "{img}", "--seeds", "{seeds}", "-o", "{Y}"],
    "islands -o": ["islands", "{lab}", "-o", "{Y}"],
    "relabel -o": ["relabel", "{lab}", "-o", "{Y}", "--map", "1:3"],
    "convert -o": ["convert", "{img}", "--labels", "{lab}", "-o", "{Y}"],
    "stats --csv": ["stats", "{lab}", "--image", "{img}", "--csv", "{Y}"],
    "view --screenshot": ["view", "{img}", "--frames", "1", "--screenshot", "{Y}"],
    "view --stats": ["view", "{img}", "--frames", "1", "--stats", "{Y}"],
}
# the bad output paths: (path template, extra args); each per slot's own extension
def bad_outputs(ext):
    return {
        "a folder": ("{outdir}", []),
        "a folder --force": ("{outdir}", ["--force"]),
        "in a missing folder": ("{O}/nowhere/x" + ext, []),
        "under a file": ("{lab}/x" + ext, []),
        "unknown extension": ("{O}/x.qqq", []),
        "empty name": ("", []),
        "the image --force": ("{img}", ["--force"]),
        "the labels --force": ("{lab}", ["--force"]),
    }
# outputs that name an input of that command only
TAKES_LABELS = {"render -o", "islands -o", "relabel -o", "convert -o", "stats --csv"}
EXT = {"render -o": ".png", "segment -o": ".nii.gz", "segment --report": ".json", "grow -o": ".nii.gz",
       "islands -o": ".nii.gz", "relabel -o": ".nii.gz", "convert -o": ".ome.zarr", "stats --csv": ".csv",
       "view --screenshot": ".png", "view --stats": ".json"}

#: (argv, text the error line must hold); {X} never appears here
OPTION_CASES = {
    "render --labels and --segment": (["render", "{img}", "--labels", "{lab}", "--segment", "-o", "{O}/r.png"],
                                      "not allowed with argument --labels"),
    "render --demo and IN": (["render", "{img}", "--demo", "-o", "{O}/r.png"], "not both"),
    "render --focus absent": (["render", "{img}", "--labels", "{lab}", "--focus", "7", "-o", "{O}/r.png"],
                              "label 7 does not occur"),
    "render --size 0x0": (["render", "{img}", "-o", "{O}/r.png", "--size", "0x0"], "--size '0x0'"),
    "render --zoom -1": (["render", "{img}", "-o", "{O}/r.png", "--zoom", "-1"], "--zoom -1"),
    "render --step 0": (["render", "{img}", "-o", "{O}/r.png", "--step", "0"], "step"),
    "render --step nan": (["render", "{img}", "-o", "{O}/r.png", "--step", "nan"], "step"),
    "grow --background absent": (["grow", "{img}", "--seeds", "{seeds}", "--background", "7", "-o",
                                  "{O}/g.nii.gz"], "background value 7 is not among the seed values"),
    "grow --background 1.5": (["grow", "{img}", "--seeds", "{seeds}", "--background", "1.5", "-o",
                               "{O}/g.nii.gz"], "--background"),
    "grow --method nope": (["grow", "{img}", "--seeds", "{seeds}", "--method", "nope", "-o", "{O}/g.nii.gz"],
                           "--method"),
    # the scan given as its own seeds grew "objects" from every voxel and wrote them, exit 0
    "grow --seeds = IMAGE": (["grow", "{img}", "--seeds", "{img}", "-o", "{O}/g.nii.gz"],
                             "--seeds names IMAGE itself"),
    "grow -o = --seeds": (["grow", "{img}", "--seeds", "{seeds}", "-o", "{seeds}", "--force"],
                          "OUT names an input (--seeds)"),
    "grow -o = --labels": (["grow", "{img}", "--seeds", "{seeds}", "--labels", "{lab}", "-o", "{lab}", "--force"],
                           "OUT names an input (--labels)"),
    "grow -o = --mask": (["grow", "{img}", "--seeds", "{seeds}", "--mask", "{lab}", "-o", "{lab}", "--force"],
                         "OUT names an input (--mask)"),
    "grow all-zero seeds": (["grow", "{img}", "--seeds", "{zeros}", "-o", "{O}/g.nii.gz"], "no painted voxels"),
    "islands --min-voxels -1": (["islands", "{lab}", "-o", "{O}/i.nii.gz", "--min-voxels", "-1"], "--min-voxels"),
    "islands --value absent": (["islands", "{lab}", "-o", "{O}/i.nii.gz", "--value", "9"], "--value 9"),
    "relabel --map absent": (["relabel", "{lab}", "-o", "{O}/r.nii.gz", "--map", "9:3"], "label 9 does not occur"),
    "relabel --map garbage": (["relabel", "{lab}", "-o", "{O}/r.nii.gz", "--map", "a:b"], "'a:b'"),
    "relabel --map empty": (["relabel", "{lab}", "-o", "{O}/r.nii.gz", "--map", ""], "--map is empty"),
    "relabel --map 1:2,1:3": (["relabel", "{lab}", "-o", "{O}/r.nii.gz", "--map", "1:2,1:3"], "maps 1 twice"),
    "relabel --map 1:1.5": (["relabel", "{lab}", "-o", "{O}/r.nii.gz", "--map", "1:1.5"], "'1:1.5'"),
    "segment --k 1000": (["segment", "{img}", "-o", "{O}/s.nii.gz", "--k", "1000"], "k=1000"),
    "segment --workers without dask": (["segment", "{img}", "-o", "{O}/s.nii.gz", "--workers", "3"],
                                       "--workers is an option of --engine dask"),
    "segment -o = --report": (["segment", "{img}", "-o", "{O}/s.nii.gz", "--report", "{O}/s.nii.gz"],
                              "--report writes JSON; give a name ending in .json"),   # never the labels
    "convert --levels 0": (["convert", "{img}", "-o", "{O}/c.ome.zarr", "--levels", "0"], "--levels 0"),
    "convert --chunks 0": (["convert", "{img}", "-o", "{O}/c.ome.zarr", "--chunks", "0"], "--chunks 0"),
    "stats --lut missing": (["stats", "{lab}", "--lut", "{missing}", "--csv", "{O}/s.csv"], "missing.nii.gz"),
    "stats --csv = --image": (["stats", "{lab}", "--image", "{img}", "--csv", "{img}", "--force"],
                              "--csv is the --image input"),
    # the labels given as their own --image gave "intensity" statistics of the label values, exit 0
    "stats --image = LABELS": (["stats", "{lab}", "--image", "{lab}", "--csv", "{O}/s.csv"],
                               "--image names LABELS itself"),
    "render --demo and --labels": (["render", "--demo", "--labels", "{lab}", "-o", "{O}/r.png"], "--demo"),
    "render --focus without labels": (["render", "{img}", "--focus", "1", "-o", "{O}/r.png"], "--focus"),
    "view --stats without --frames": (["view", "{img}", "--stats", "{O}/v.json"], "--frames"),
    "view --screenshot = --stats": (["view", "{img}", "--frames", "1", "--screenshot", "{O}/v.png", "--stats",
                                     "{O}/v.png"], "--stats writes JSON"),   # so never the .png
}

def _cases() -> dict:
    """name -> (argv template, template of a text the error line must hold)."""
    cases = {}
    for slot, argv in IMAGE_SLOTS.items():
        for bad in BAD_FILES + BAD_IMAGES:
            cases[f"{slot} <- {bad}"] = ([a.replace("{X}", "{%s}" % bad) for a in argv], NAMES[bad])
    for slot, argv in LABEL_SLOTS.items():
        # another grid is wrong only beside an image; alone those files are good labels
        for bad in BAD_FILES + (BAD_LABELS if "{img}" in argv else ["floatlab", "lab4d"]):
            cases[f"{slot} <- {bad}"] = ([a.replace("{X}", "{%s}" % bad) for a in argv], NAMES[bad])
    for slot, argv in OUTPUT_SLOTS.items():
        option = OPTION_OF[slot]
        for bad, (path, extra) in bad_outputs(EXT[slot]).items():
            if bad == "the labels --force" and slot not in TAKES_LABELS:
                continue
            if bad == "the image --force" and "{img}" not in argv:
                continue
            must = option if bad == "empty name" else path
            if bad == "unknown extension" and slot in JSON_OUTPUTS:
                must = f"{path}: {option} writes JSON; give a name ending in .json"
            if bad == "under a file":
                must = "{lab}: is a file, not a folder"
            cases[f"{slot} -> {bad}"] = ([a.replace("{Y}", path) for a in argv] + extra, must)
    cases.update(OPTION_CASES)
    return cases


JSON_OUTPUTS = {"segment --report", "view --stats"}
OPTION_OF = {"render -o": "-o/--output", "segment -o": "-o/--output", "segment --report": "--report",
             "grow -o": "-o/--output", "islands -o": "-o/--output", "relabel -o": "-o/--output",
             "convert -o": "-o/--output", "stats --csv": "--csv", "view --screenshot": "--screenshot",
             "view --stats": "--stats"}
CASES = _cases()


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    d = tmp_path_factory.mktemp("robust2") / "base"
    make_files(d)
    return d


def _files(folder: Path) -> dict:
    names = {k: v for k, v in NAMES.items()}
    names.update(img="img.nii.gz", lab="lab.nii.gz", seeds="seeds.nii.gz", zeros="zeros.nii.gz",
                 outdir="outdir")
    return {k: folder / v for k, v in names.items()}


def _status(argv) -> int:
    """The exit status of ``tagcast ARGV`` (argparse's refusals exit by SystemExit)."""
    try:
        return main(argv)
    except SystemExit as stop:
        return stop.code


def _one_error_line(err: str) -> str:
    """The one ``tagcast: error:`` line (warnings and notes aside; a command's own progress and
    kernel-compile notices, ``segment: …``, are not tagcast's lines)."""
    lines = [ln for ln in err.strip().splitlines() if ln.startswith("tagcast")
             and not ln.startswith(("tagcast: warning:", "tagcast: note:"))]
    assert "Traceback" not in err, err
    assert len(lines) == 1 and lines[0].startswith("tagcast: error: "), err
    return lines[0]


#: known failures, strict: a fix shows here (none left: the three of 917ff2c are fixed)
KNOWN: dict = {}


def _params(names):
    return [pytest.param(*(n if isinstance(n, tuple) else (n,)),
                         marks=[pytest.mark.xfail(strict=True, reason=KNOWN[n])] if n in KNOWN else [])
            for n in names]


@pytest.mark.parametrize("name", _params(CASES))
def test_bad_input_is_one_line_exit_2_and_writes_nothing(base, tmp_path, capsys, name):
    case = tmp_path / "case"
    shutil.copytree(base, case)
    out = case / "out"
    out.mkdir()
    files = _files(case)
    inputs = {p: p.read_bytes() for k, p in files.items() if k in ("img", "lab", "seeds", "zeros")}
    template, must = CASES[name]
    argv = [a.format(O=out, **files) for a in template]
    assert _status(argv) == 2, capsys.readouterr().err
    line = _one_error_line(capsys.readouterr().err)
    assert must.format(O=out, **files) in line, line
    assert sorted(out.rglob("*")) == [] and sorted(files["outdir"].iterdir()) == []
    assert all(p.read_bytes() == b for p, b in inputs.items()), "an input was changed"
    leftovers = [p for p in case.rglob(".tagcast-*")]
    assert leftovers == [], leftovers


#: every command's outputs: (argv, the names it writes in {O}); each is interrupted in turn
WRITES = {
    "render": (["render", "{img}", "--labels", "{lab}", "-o", "{O}/r.png"], ["r.png"]),
    "segment + report": (["segment", "{img}", "-o", "{O}/s.nii.gz", "--report", "{O}/s.json"],
                         ["s.nii.gz", "s.json"]),
    "segment .mhd": (["segment", "{img}", "-o", "{O}/s.mhd"], ["s.mhd", "s.zraw"]),
    "segment masks": (["segment", "{img}", "-o", "{O}/masks/"], ["masks"]),
    "grow .seg.nrrd": (["grow", "{img}", "--seeds", "{seeds}", "-o", "{O}/g.seg.nrrd"], ["g.seg.nrrd"]),
    "islands": (["islands", "{lab}", "-o", "{O}/i.nrrd"], ["i.nrrd"]),
    "relabel": (["relabel", "{lab}", "-o", "{O}/r.nii.gz", "--map", "1:3"], ["r.nii.gz"]),
    "convert": (["convert", "{img}", "--labels", "{lab}", "-o", "{O}/c.ome.zarr"], ["c.ome.zarr"]),
    "stats": (["stats", "{lab}", "--image", "{img}", "--csv", "{O}/s.csv"], ["s.csv"]),
    "view": (["view", "{img}", "--frames", "1", "--screenshot", "{O}/v.png", "--stats", "{O}/v.json"],
             ["v.png", "v.json"]),
}
INTERRUPTS = [(cmd, name) for cmd, (_, names) in WRITES.items() for name in names]


def _temporary_of(path, name: str) -> bool:
    """Whether ``path`` is (inside) the atomic writer's temporary for output ``name``."""
    return any(part.startswith(".tagcast-p") and part.endswith("-" + name) for part in Path(path).parts)


@pytest.mark.parametrize("command,name", _params(INTERRUPTS), ids=[f"{c}: {n}" for c, n in INTERRUPTS])
def test_an_interrupted_write_leaves_no_output(base, tmp_path, capsys, monkeypatch, command, name):
    """Ctrl+C while output ``name``'s data is synced (written, not yet renamed): exit 130 with
    "no output was written", and none of the command's outputs nor a temporary is left."""
    import tagcast.atomic as atomic

    case = tmp_path / "case"
    shutil.copytree(base, case)
    out = case / "out"
    out.mkdir()
    files = _files(case)
    hits = []
    real = atomic.fsync_file

    def interrupted(path):
        if _temporary_of(path, name):
            hits.append(path)
            raise KeyboardInterrupt
        real(path)

    monkeypatch.setattr(atomic, "fsync_file", interrupted)
    template, _ = WRITES[command]
    assert _status([a.format(O=out, **files) for a in template]) == 130
    assert hits, f"{name} was not written through tagcast.atomic"
    said = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("tagcast: ")]
    assert said == ["tagcast: error: interrupted (Ctrl+C); no output was written"], said
    assert sorted(p.name for p in out.iterdir()) == []
