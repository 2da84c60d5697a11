"""The failures of issue 23's sweep, each with the check that failed before the fix.

(The bad inputs that must be one-line errors are in tests/corpus; kills and concurrent runs in
tests/corpus/test_signals.py.)
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

import nibabel as nib
import numpy as np
import pytest

from tagcast.cli.main import main
from tagcast.errors import TagcastError
from tagcast.io import load_labels, load_volume


def _nii(path, arr, affine=None):
    arr = np.asarray(arr)
    nib.save(nib.Nifti1Image(arr, np.eye(4) if affine is None else affine, dtype=arr.dtype),
             str(path))
    return path


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tagcast: error: "), err
    return err[0]


def _labels():
    lab = np.zeros((12, 10, 8), np.uint8)
    lab[1:4, 1:4, 1:4] = 3
    lab[7:10, 6:9, 4:7] = 3
    lab[5, 5, 5] = 9
    return lab


# ---- data loss / silently wrong ---------------------------------------------------------------
@pytest.mark.parametrize("option", ["--stats", "--screenshot"])
def test_view_refuses_to_overwrite_stats_or_screenshot_without_force(tmp_path, capsys, option):
    victim = _nii(tmp_path / "labels.nii.gz", _labels())
    before = victim.read_bytes()
    # an earlier stats.json or shot.png, which only --force replaces
    name = str(tmp_path / ("stats.json" if option == "--stats" else "shot.png"))
    Path(name).write_bytes(b"precious")
    rc = main(["view", "--demo", "--frames", "1", option, name])
    assert rc == 2 and "--force" in _one_error_line(capsys)
    assert victim.read_bytes() == before
    assert Path(name).read_bytes() == b"precious"


def test_uint64_label_values_above_2_53_stay_exact_and_above_2_63_are_refused(tmp_path):
    big = np.zeros((4, 4, 4), np.uint64)
    big[0, 0, 0] = 2 ** 53 + 1
    big[1, 1, 1] = 2 ** 60 + 3
    labels = load_labels(_nii(tmp_path / "big.nii", big))
    assert labels.values.tolist() == [0, 2 ** 53 + 1, 2 ** 60 + 3]
    assert int(labels.original()[0, 0, 0]) == 2 ** 53 + 1
    big[2, 2, 2] = 2 ** 63 + 5
    with pytest.raises(TagcastError, match="above 2\\^63"):
        load_labels(_nii(tmp_path / "huge.nii", big))


def test_an_edited_label_histogram_cache_entry_is_not_trusted(tmp_path, capsys):
    lab = np.zeros((20, 20, 20), np.uint16)
    lab[2:8, 2:8, 2:8] = 5
    lab[10:15, 10:15, 10:15] = 300
    src = _nii(tmp_path / "lab.nii", lab)
    os.utime(src, (1e9, 1e9))          # not a file still being written: the cache keeps it
    root = Path(os.environ["TAGCAST_PYRAMID_CACHE"])
    before = set(root.rglob("level0.histogram.npz"))
    assert load_labels(src).values.tolist() == [0, 5, 300]     # counted and cached
    entries = set(root.rglob("level0.histogram.npz")) - before
    assert entries
    for entry in entries:      # the sweep's edit: label 300's voxels moved to label 6
        with np.load(entry) as z:
            arrays = {k: z[k] for k in z.files}
        hits = arrays["hits"]
        if hits.shape == (65536,) and hits[300]:
            hits[6], hits[300] = hits[300], 0
            np.savez(entry, **arrays)
    out = tmp_path / "out.nii.gz"
    assert main(["relabel", str(src), "-o", str(out), "--map", "5:1"]) == 0
    back = np.asarray(nib.load(str(out)).dataobj)
    assert int((back == 300).sum()) == 125 and int((back == 1).sum()) == 216


def test_convert_force_never_deletes_files_that_are_not_part_of_the_image(tmp_path, capsys):
    img = _nii(tmp_path / "img.nii.gz", np.arange(16 ** 3, dtype=np.int16).reshape(16, 16, 16))
    out = tmp_path / "x.ome.zarr"
    assert main(["convert", str(img), "-o", str(out), "--chunks", "8"]) == 0
    capsys.readouterr()
    (out / "my_notes.txt").write_text("keep")
    assert main(["convert", str(img), "-o", str(out), "--chunks", "8", "--force"]) == 2
    assert "my_notes.txt" in _one_error_line(capsys)
    assert (out / "my_notes.txt").read_text() == "keep"
    (out / "my_notes.txt").unlink()
    assert main(["convert", str(img), "-o", str(out), "--chunks", "8", "--force"]) == 0


def test_a_stale_partial_of_a_killed_convert_is_removed_by_the_next_run(tmp_path):
    import subprocess
    import sys

    dead = int(subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                              capture_output=True, text=True).stdout)
    img = _nii(tmp_path / "img.nii.gz", np.ones((16, 16, 16), np.int16))
    stale = tmp_path / f".y.ome.zarr.partial-{dead}"       # older tagcast's temporary name
    (stale / "s0").mkdir(parents=True)
    assert main(["convert", str(img), "-o", str(tmp_path / "y.ome.zarr"), "--chunks", "8"]) == 0
    assert not stale.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_dicom_folder_with_a_stray_nifti_is_read_as_the_dicom_series(tmp_path):
    from tests.io.test_io_samples import coronal_geometry, write_dicom_series

    folder = tmp_path / "series"
    write_dicom_series(folder, coronal_geometry(cols=4, rows=3, n_slices=5))
    _nii(folder / "notes.nii.gz", np.ones((2, 2, 2), np.uint8))
    vol = load_volume(folder)
    assert vol.metadata["format"] == "DICOM" and sorted(vol.data.shape) == [3, 4, 5]


def test_a_slice_of_another_orientation_in_a_series_is_left_out_and_said_so(tmp_path):
    import pydicom

    from tests.io.test_io_samples import coronal_geometry, write_dicom_series

    folder = tmp_path / "series"
    files = write_dicom_series(folder, coronal_geometry(cols=4, rows=3, n_slices=6))
    ds = pydicom.dcmread(str(files[0]))
    ds.ImageOrientationPatient = [1, 0, 0, 0, 1, 0]     # an axial localiser in a coronal series
    ds.save_as(str(files[0]))
    vol = load_volume(folder)
    assert 5 in vol.data.shape
    said = " ".join(vol.metadata["warnings"])
    assert "another orientation or size" in said and "echoes" not in said


def test_grow_on_float_values_near_1e23_grows_the_objects(tmp_path, capsys):
    img = np.zeros((16, 16, 16), np.float32)
    img[:, :, 8:] = 1e23
    img += np.random.default_rng(0).random(img.shape).astype(np.float32) * 1e21
    seeds = np.zeros(img.shape, np.uint8)
    seeds[4, 4, 2], seeds[4, 4, 12] = 1, 2
    out = tmp_path / "g.nii.gz"
    assert main(["grow", str(_nii(tmp_path / "i.nii.gz", img)), "--seeds",
                 str(_nii(tmp_path / "s.nii.gz", seeds)), "-o", str(out)]) == 0
    got = np.asarray(nib.load(str(out)).dataobj)
    assert np.all(got[:, :, :8] == 1) and np.all(got[:, :, 8:] == 2)


def test_mhd_output_whose_voxel_file_exists_is_refused_before_the_work(tmp_path, capsys,
                                                                      monkeypatch):
    import tagcast.model.label_edits as le

    lab = _nii(tmp_path / "lab.nii.gz", _labels())
    (tmp_path / "o.zraw").write_bytes(b"old voxels")
    monkeypatch.setattr(le, "islands", lambda *a, **k: pytest.fail("the work started"))
    assert main(["islands", str(lab), "-o", str(tmp_path / "o.mhd")]) == 2
    assert "o.zraw" in _one_error_line(capsys)
    assert (tmp_path / "o.zraw").read_bytes() == b"old voxels"


def test_a_multi_series_tiff_warns_that_only_the_first_was_read(tmp_path):
    import tifffile

    path = tmp_path / "two.tif"
    with tifffile.TiffWriter(str(path)) as tw:
        tw.write(np.zeros((3, 6, 5), np.uint16), contiguous=False)
        tw.write(np.zeros((7, 3), np.uint16), contiguous=False)
    vol = load_volume(path)
    assert any("2 image series" in w for w in vol.metadata["warnings"])


# ---- resources: one line, exit 2 ------------------------------------------------------------
def test_memory_error_in_relabel_is_one_line(tmp_path, capsys, monkeypatch):
    import tagcast.model.label_edits as le

    def no_memory(*a, **k):
        raise MemoryError()

    monkeypatch.setattr(le, "relabel", no_memory)
    out = tmp_path / "o.nii.gz"
    assert main(["relabel", str(_nii(tmp_path / "l.nii.gz", _labels())), "-o", str(out),
                 "--map", "3:1"]) == 2
    assert "out of memory" in _one_error_line(capsys)
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_a_full_disk_in_convert_is_one_line_and_leaves_nothing(tmp_path, capsys, monkeypatch):
    import tagcast.io.zarr_io as zio

    def full(folder, *a, **k):
        Path(folder).mkdir()
        (Path(folder) / "half").write_bytes(b"x")
        raise OSError(errno.ENOSPC, "No space left on device", str(folder))

    monkeypatch.setattr(zio, "write_ome_zarr", full)
    img = _nii(tmp_path / "img.nii.gz", np.ones((16, 16, 16), np.int16))
    out = tmp_path / "c.ome.zarr"
    assert main(["convert", str(img), "-o", str(out)]) == 2
    assert "disk is full" in _one_error_line(capsys)
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


@pytest.mark.parametrize("value", ["abc", "nan", "inf", "-5"])
def test_a_bad_cache_size_is_a_warning_and_the_default(tmp_path, monkeypatch, value):
    from tagcast.io.pyramid_cache import DEFAULT_MAX_MB, PyramidCache

    said = []
    monkeypatch.setenv("TAGCAST_CACHE_MB", value)
    cache = PyramidCache(tmp_path, warn=said.append)
    assert cache.max_bytes == DEFAULT_MAX_MB * 2 ** 20
    assert len(said) == 1 and "TAGCAST_CACHE_MB" in said[0]


def test_a_kernel_cache_that_cannot_be_written_is_a_warning(tmp_path, monkeypatch):
    """numba raised the cache write's OSError out of the compile: every command failed."""
    import importlib
    import sys

    from numba.core import caching

    from tagcast._numba_cache import _save_failed, guard_cache_writes

    def disk_full(self, sig, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(caching.Cache, "_save_overload", disk_full)
    said = []
    monkeypatch.setattr(caching.Cache, "_tagcast_guarded", False, raising=False)
    monkeypatch.setattr(caching.Cache, "_guard_against_spurious_io_errors",
                        caching.Cache._guard_against_spurious_io_errors)
    _save_failed.clear()
    guard_cache_writes(warn=said.append)
    mod = tmp_path / "kernel_for_cache_test.py"
    mod.write_text("from numba import njit\n@njit(cache=True)\ndef twice(x):\n    return 2 * x\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    kernel = importlib.import_module("kernel_for_cache_test")
    try:
        assert kernel.twice(21) == 42
    finally:
        sys.modules.pop("kernel_for_cache_test", None)
    assert len(said) == 1 and "disk is full" in said[0]


# ---- slow -------------------------------------------------------------------------------------
def test_islands_looks_at_each_object_inside_its_own_box(tmp_path, capsys, monkeypatch):
    """The sweep: islands took voxels × objects (128³ with 2,000 objects: 49 s).  Each object
    is now split inside its bounding box: the voxels looked at add up to about the volume."""
    import tagcast.model.label_edits as le

    lab = np.zeros((40, 40, 40), np.uint16)
    n = 0
    for x in range(0, 40, 5):
        for y in range(0, 40, 5):
            for z in range(0, 40, 10):
                n += 1
                lab[x:x + 2, y:y + 2, z:z + 2] = n
                lab[x + 3, y + 3, z + 5] = n              # a second piece of each object
    seen = []
    real = le.islands

    def counting(labels, value, **kw):
        seen.append(labels.size)
        return real(labels, value, **kw)

    monkeypatch.setattr(le, "islands", counting)
    out = tmp_path / "o.nii.gz"
    assert main(["islands", str(_nii(tmp_path / "l.nii.gz", lab)), "-o", str(out)]) == 0
    assert len(seen) == n == 256
    assert sum(seen) < lab.size            # was n × lab.size
    back = np.asarray(nib.load(str(out)).dataobj)
    assert len(np.unique(back)) == 2 * n + 1      # every second piece got its own value


def test_a_level_chosen_for_the_gl_size_limit_does_not_blame_the_budget(tmp_path, capsys,
                                                                       monkeypatch):
    """The sweep read 'needs 0 MB … more than the budget of 5857 MB' when the GL 3D texture
    limit, not the budget, made render choose a coarser level."""
    import tagcast.renderer.context as context

    real = context.gl_limits
    monkeypatch.setattr(context, "gl_limits", lambda ctx: dict(real(ctx), max_3d=32))
    img = _nii(tmp_path / "i.nii.gz", np.ones((48, 40, 40), np.int16))
    assert main(["render", str(img), "-o", str(tmp_path / "r.png"), "--size", "64x64"]) == 0
    err = capsys.readouterr().err
    assert "3D texture limit of 32" in err and "more than the budget" not in err


def test_numpy_runtime_warnings_stay_off_stderr(capsys):
    """The one line says what matters; 'RuntimeWarning: overflow encountered' lines leaked."""
    from tagcast.cli.run_guard import guarded

    def noisy(args):
        with np.errstate(over="warn"):
            np.float32(3e38) * np.float32(10)
        return 0

    import warnings

    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter("always")     # as a plain interpreter shows them
        assert guarded(noisy, None) == 0
    assert not [w for w in shown if issubclass(w.category, RuntimeWarning)]
    assert capsys.readouterr().err == ""


def test_a_file_that_cannot_be_mapped_for_memory_is_not_called_corrupt(tmp_path, monkeypatch):
    """Under ulimit -v a memory map fails with ENOMEM: that said 'the file is corrupt'."""
    import nibabel

    src = _nii(tmp_path / "v.nii", np.ones((4, 4, 4), np.int16))

    def no_memory(*a, **k):
        raise OSError(errno.ENOMEM, "Cannot allocate memory")

    monkeypatch.setattr(nibabel, "load", no_memory)
    with pytest.raises(TagcastError, match="not enough memory") as err:
        load_volume(src)
    assert "corrupt" not in str(err.value)
