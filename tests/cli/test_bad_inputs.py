"""Bad input never shows a traceback: the corpus through the real CLI, and fuzzed bytes.

Each corpus entry runs ``python3 -m tagcast info …`` in a subprocess and must exit 2 with exactly
one stderr line ``tagcast: error: …`` that names the file.  The command corpus (issue 14) does
the same for LUT files, ``segment --params``, ``render`` options and output paths, and checks
that a refused run wrote none of its outputs.  The hypothesis test corrupts valid
files of every format (truncation, overwritten bytes, inserted junk); only TagcastError may
escape the loaders.
"""

from __future__ import annotations

import atexit
import gzip
import os
import shutil
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

import nibabel as nib
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tagcast.errors import TagcastError
from tagcast.io import load_labels, load_volume
from tests.io.test_io_samples import coronal_geometry, write_dicom_series, write_samples
from tests.unprivileged import unprivileged
from tests.waiting import HANG_S

REPO = Path(__file__).resolve().parents[2]
RANDOM = np.random.default_rng(1234).bytes(3000)


def _nii(path, arr, affine=None):
    nib.save(nib.Nifti1Image(arr, np.eye(4) if affine is None else affine), str(path))
    return path


def _build_corpus(d: Path) -> dict[str, tuple[list[str], str]]:
    """name → (extra CLI args, the file name the message must contain)."""
    corpus: dict[str, tuple[list[str], str]] = {}

    def add(name, path, *extra):
        corpus[name] = ([str(path), *map(str, extra)], Path(path).name)

    add("missing path", d / "missing.nii.gz")
    for ext in ("nii.gz", "nii", "nrrd", "dcm", "tif", "npy", "png"):
        (d / f"empty.{ext}").write_bytes(b"")
        add(f"empty .{ext}", d / f"empty.{ext}")
        (d / f"random.{ext}").write_bytes(RANDOM)
        add(f"random bytes .{ext}", d / f"random.{ext}")
    (d / "random.npz").write_bytes(b"PK\x03\x04" + RANDOM)
    add("random bytes .npz", d / "random.npz")
    (d / "mystery.xyz").write_bytes(RANDOM)
    add("unknown format", d / "mystery.xyz")

    full = _nii(d / "full.nii.gz", np.random.default_rng(0).normal(size=(20, 20, 20)).astype(np.float32))
    blob = full.read_bytes()
    (d / "truncated.nii.gz").write_bytes(blob[: len(blob) // 2])
    add("truncated .nii.gz", d / "truncated.nii.gz")
    raw = gzip.decompress(blob)
    (d / "truncated.nii").write_bytes(raw[: len(raw) - 1000])
    add("truncated .nii", d / "truncated.nii")
    huge = bytearray(raw)
    huge[42:48] = struct.pack("<3h", 30000, 30000, 30000)  # dim[1..3]: a lying header
    (d / "huge_header.nii").write_bytes(bytes(huge))
    add("header claims huge dims", d / "huge_header.nii")
    (d / "huge_header.nii.gz").write_bytes(gzip.compress(bytes(huge)))
    add("compressed header claims huge dims", d / "huge_header.nii.gz")

    np.save(d / "line.npy", np.arange(12.0))
    add("1D array .npy", d / "line.npy")
    _nii(d / "line.nii", np.arange(12, dtype=np.float32))
    add("1D array .nii", d / "line.nii")
    _nii(d / "time.nii.gz", np.zeros((4, 4, 4, 3), np.float32))
    add("4D array", d / "time.nii.gz")
    np.save(d / "five.npy", np.zeros((2, 2, 2, 2, 2)))
    add("5D array", d / "five.npy")

    nan = np.zeros((4, 4, 4), np.float32)
    nan[1, 2, 3] = np.nan
    _nii(d / "nan.nii.gz", nan)
    add("NaN in data", d / "nan.nii.gz")
    inf = np.zeros((4, 4, 4))
    inf[0, 0, 0] = np.inf
    np.save(d / "inf.npy", inf)
    add("Inf in data", d / "inf.npy")

    (d / "no_dicom").mkdir()
    (d / "no_dicom" / "readme.txt").write_text("nothing to see")
    add("folder without DICOM", d / "no_dicom")
    (d / "empty_folder").mkdir()
    add("empty folder", d / "empty_folder")
    series = d / "broken_series"
    files = write_dicom_series(series, coronal_geometry(n_slices=4))
    files[1].write_bytes(files[1].read_bytes()[:-100])  # one slice's pixel data cut short
    add("DICOM series with a truncated slice", series)

    add("undecodable compressed DICOM", _jpeg2000_slice(d / "j2k"))

    ct = _nii(d / "ct.nii.gz", np.zeros((6, 5, 4), np.int16))
    seg = _nii(d / "seg.nii.gz", np.zeros((6, 5, 3), np.uint8))
    add("labels grid mismatch", seg, "--like", ct)
    np.save(d / "objects.npy", np.full((3, 3, 3), 0.25, np.float32))
    add("non-integer data as labels", d / "objects.npy", "--labels")
    return corpus


def _jpeg2000_slice(folder: Path) -> Path:
    """A one-slice series whose pixel data claims JPEG 2000 but is not decodable."""
    import pydicom
    from pydicom.encaps import encapsulate
    from pydicom.uid import JPEG2000Lossless

    path = write_dicom_series(folder, coronal_geometry(n_slices=1))[0]
    ds = pydicom.dcmread(str(path))
    ds.file_meta.TransferSyntaxUID = JPEG2000Lossless
    ds.PixelData = encapsulate([b"\xff\x4f\xff\x51" + bytes(40)])
    ds["PixelData"].VR = "OB"
    ds.save_as(str(path))
    return folder


# Built at import because the parametrisation needs the names; removed when the process exits.
_CORPUS_DIR = Path(tempfile.mkdtemp(prefix="tagcast-bad-"))
atexit.register(shutil.rmtree, _CORPUS_DIR, ignore_errors=True)
CORPUS = _build_corpus(_CORPUS_DIR)


@pytest.mark.parametrize("name", sorted(CORPUS))
def test_bad_input_gives_one_clean_error_line(name):
    args, file_name = CORPUS[name]
    env = {k: v for k, v in os.environ.items() if k != "TAGCAST_DEBUG"}
    proc = subprocess.run([sys.executable, "-m", "tagcast", "info", *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=HANG_S)
    assert proc.returncode == 2, (name, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, (name, proc.stderr)
    assert lines[0].startswith("tagcast: error: "), lines[0]
    assert file_name in lines[0], lines[0]
    assert "Traceback" not in proc.stderr and proc.stdout == ""


# ---- fuzzing ---------------------------------------------------------------------------------
_SAMPLE_DIR = Path(tempfile.mkdtemp(prefix="tagcast-fuzz-"))
atexit.register(shutil.rmtree, _SAMPLE_DIR, ignore_errors=True)
SAMPLES = write_samples(_SAMPLE_DIR / "ok")
FUZZ_TARGETS = [n for n in SAMPLES if n != "series"]

mutation = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0, 1)),
    st.tuples(st.just("flip"), st.lists(st.tuples(st.floats(0, 1), st.integers(0, 255)),
                                        min_size=1, max_size=12)),
    st.tuples(st.just("insert"), st.floats(0, 1), st.binary(min_size=1, max_size=64)),
    st.tuples(st.just("header"), st.lists(st.tuples(st.integers(0, 400), st.integers(0, 255)),
                                          min_size=1, max_size=6)),
)


def corrupt(blob: bytes, how) -> bytes:
    """Apply one mutation: cut at a fraction, overwrite bytes, insert junk, or hit the header."""
    kind = how[0]
    if kind == "truncate":
        return blob[: int(how[1] * len(blob))]
    out = bytearray(blob)
    if kind == "insert":
        at = int(how[1] * len(out))
        return bytes(out[:at] + how[2] + out[at:])
    for pos, value in how[1]:
        i = min(int(pos * (len(out) - 1)), len(out) - 1) if kind == "flip" else min(pos, len(out) - 1)
        out[i] = value
    return bytes(out)


def _load_everything(path: Path) -> None:
    try:
        vol = load_volume(path)
    except TagcastError:
        return
    try:
        load_labels(path, like=vol)
    except TagcastError:
        pass


@pytest.mark.parametrize("name", FUZZ_TARGETS)
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(how=mutation)
def test_corrupted_files_only_raise_tagcast_errors(name, how):
    blob = SAMPLES[name].read_bytes()
    target = _SAMPLE_DIR / "fuzz" / name
    target.parent.mkdir(exist_ok=True)
    target.write_bytes(corrupt(blob, how))
    _load_everything(target)


@settings(max_examples=20, deadline=None)
@given(how=mutation, which=st.integers(0, 2))
def test_corrupted_slice_in_a_dicom_series_only_raises_tagcast_errors(how, which):
    folder = _SAMPLE_DIR / "fuzz_series"
    shutil.rmtree(folder, ignore_errors=True)
    shutil.copytree(SAMPLES["series"], folder)
    victim = sorted(folder.iterdir())[which]
    victim.write_bytes(corrupt(victim.read_bytes(), how))
    _load_everything(folder)


# ---- issue 14: every command's bad input, through the real CLI --------------------------------
def _build_command_corpus(d: Path) -> dict[str, tuple[list[str], str, list[Path]]]:
    """name → (argv after ``tagcast``, text the error line must contain, paths that must not
    exist afterwards: outputs of a refused run)."""
    corpus: dict[str, tuple[list[str], str, list[Path]]] = {}
    image = d / "scan.npy"
    np.save(image, np.random.default_rng(3).normal(size=(12, 12, 12)).astype(np.float32))
    out = d / "labels.nii.gz"

    # LUT files with a label value of 5,000 digits, and one over the entry limit
    digits = "9" * 5000
    for name, text in (("huge.ctbl", f"{digits} big 1 2 3 255\n"),
                       ("huge.label", f'{digits} 1 2 3 1 1 1 "big"\n'),
                       ("huge.json", '{"format": "tagcast-lut", "objects": [{"label": ' + digits
                        + ', "rgba": [1, 0, 0]}]}'),
                       ("many.ctbl", "".join(f"{i} n{i} 1 2 3 255\n" for i in range(1, 70_002)))):
        (d / name).write_text(text)
        corpus[f"LUT {name}"] = (["info", "--demo", "--lut", str(d / name)], name, [])

    # --params
    def params(name, content, must):
        path = d / name
        path.write_bytes(content if isinstance(content, bytes) else content.encode())
        corpus[f"--params {name}"] = (["segment", str(image), "-o", str(out), "--params", str(path)],
                                      must, [out])

    params("latin1.json", '{"seed": 1, "name": "Fran\xe7ois"}'.encode("latin-1"), "UTF-8")
    params("clip_str.json", '{"clip_percentiles": "ab"}', "clip_percentiles")
    params("clip_three.json", '{"clip_percentiles": [1, 2, 3]}', "clip_percentiles")
    params("ambiguity.json", '{"fisher_ambiguity": "x"}', "fisher_ambiguity")
    params("seed_str.json", '{"seed": "x"}', "seed")
    params("seed_float.json", '{"seed": 1.5}', "seed")
    params("seed_negative.json", '{"seed": -1}', "seed")
    params("som_huge.json", '{"som_rows": 100000, "som_cols": 100000}', "som_rows")
    params("som_steps.json", '{"som_steps": 1e12}', "som_steps")
    params("nested.json", "[" * 100_000 + "]" * 100_000, "nested")

    # render options
    def render(name, *extra, must):
        corpus[f"render {name}"] = (["render", "--demo", "--demo-size", "16", *extra, "-o",
                                     str(d / "r.png")], must, [d / "r.png"])

    render("--size 16384x16384", "--size", "16384x16384", must="16384x16384")
    render("--azimuth inf", "--azimuth", "inf", must="--azimuth")
    render("--azimuth nan", "--azimuth", "nan", must="--azimuth")
    render("--focus ''", "--focus", "", must="--focus")
    render("--focus 0", "--focus", "0", must="--focus")
    render("--object-mode ,", "--object-mode", ",", must="--object-mode")
    render("--background with alpha 2", "--background", "0.5,0.5,0.5,2", must="--background")

    # outputs checked before the work starts, all outputs or none
    (d / "a_folder").mkdir()
    corpus["segment -o into a missing folder"] = (
        ["segment", str(image), "-o", str(d / "nowhere" / "l.nii.gz")], "nowhere", [])
    corpus["segment -o unknown format"] = (["segment", str(image), "-o", str(d / "l.xyz")], "l.xyz",
                                           [d / "l.xyz"])
    corpus["segment -o a folder --force"] = (["segment", str(image), "-o", str(d / "a_folder"),
                                              "--force"], "a_folder", [])
    corpus["segment --report into a missing folder"] = (
        ["segment", str(image), "-o", str(out), "--report", str(d / "nowhere" / "r.json")],
        "r.json", [out])
    return corpus


_COMMAND_DIR = Path(tempfile.mkdtemp(prefix="tagcast-bad-cmd-"))
atexit.register(shutil.rmtree, _COMMAND_DIR, ignore_errors=True)
COMMAND_CORPUS = _build_command_corpus(_COMMAND_DIR)


@pytest.mark.parametrize("name", sorted(COMMAND_CORPUS))
def test_bad_command_input_gives_one_clean_error_line_and_no_output(name):
    argv, must, absent = COMMAND_CORPUS[name]
    env = {k: v for k, v in os.environ.items() if k != "TAGCAST_DEBUG"}
    proc = subprocess.run([sys.executable, "-m", "tagcast", *argv], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=300)
    lines = [ln for ln in proc.stderr.strip().splitlines() if not ln.startswith("tagcast: warning:")]
    assert proc.returncode == 2, (name, proc.stderr[-2000:])
    assert len(lines) == 1 and lines[0].startswith("tagcast: error: "), (name, proc.stderr[-2000:])
    assert must in lines[0], lines[0]
    assert "Traceback" not in proc.stderr
    for path in absent:
        assert not path.exists(), f"{name}: {path} was written"


def test_segment_into_a_read_only_folder_is_refused_before_the_work(tmp_path):
    """As root too (CI): the command runs without CAP_DAC_OVERRIDE (tests/unprivileged.py), so
    the folder's mode applies — this test used to skip as root, the suite's only skip."""
    image = tmp_path / "scan.npy"
    np.save(image, np.zeros((8, 8, 8), np.float32))
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        proc = subprocess.run(unprivileged([sys.executable, "-m", "tagcast", "segment", str(image),
                                            "-o", str(folder / "l.nii.gz")]),
                              cwd=REPO, capture_output=True, text=True, timeout=HANG_S)
    finally:
        folder.chmod(0o755)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tagcast: error: ") and \
        str(folder) in lines[0] and "cannot write in" in lines[0], proc.stderr
    assert os.listdir(folder) == []                   # nothing written, no temporary left


def _read_only_mount_works(folder: Path) -> bool:
    if shutil.which("unshare") is None:
        return False
    probe = subprocess.run(["unshare", "-m", "sh", "-c", f"mount --bind '{folder}' '{folder}' && "
                            f"mount -o remount,ro,bind '{folder}' && ! touch '{folder}/probe'"],
                           capture_output=True, timeout=30)
    return probe.returncode == 0


@pytest.mark.parametrize("command", ["segment", "render", "view"])
def test_output_on_a_read_only_file_system_is_a_clean_error(tmp_path, command):
    """EROFS: OSError escaped from the atomic writer's clean-up (atomic.py:36)."""
    ro = tmp_path / "ro"
    ro.mkdir()
    if not _read_only_mount_works(ro):
        pytest.skip("needs 'unshare -m' and bind mounts (root in a mount namespace) for a read-only folder")
    image = tmp_path / "scan.npy"
    np.save(image, np.zeros((8, 8, 8), np.float32))
    argv = {"segment": ["segment", str(image), "-o", str(ro / "l.nii.gz")],
            "render": ["render", "--demo", "--demo-size", "16", "-o", str(ro / "x.png")],
            "view": ["view", "--frames", "1", "--screenshot", str(ro / "s.png")]}[command]
    cli = " ".join(f"'{a}'" for a in [sys.executable, "-m", "tagcast", *argv])
    proc = subprocess.run(["unshare", "-m", "sh", "-c", f"mount --bind '{ro}' '{ro}' && "
                           f"mount -o remount,ro,bind '{ro}' && cd '{REPO}' && exec {cli}"],
                          capture_output=True, text=True, timeout=300)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert len(lines) == 1 and lines[0].startswith("tagcast: error: "), proc.stderr[-2000:]
    assert "read-only" in lines[0] and "Traceback" not in proc.stderr
    assert "segment:" not in proc.stderr  # refused before any work
