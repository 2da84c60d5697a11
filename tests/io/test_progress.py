"""Reading progress: compressed files report monotone progress to 100 %, the hook can cancel,
the CLI prints it on stderr only for reads over a second."""

from __future__ import annotations

import io

import nibabel as nib
import numpy as np
import pytest

from tagcast.io.load import load_labels, load_volume
from tagcast.progress import Cancelled, StderrProgress, reporting


def _volume():
    rng = np.random.default_rng(3)
    return rng.integers(-1000, 1000, (96, 80, 60)).astype(np.int16)


def _files(tmp_path):
    import nrrd
    import tifffile

    arr = _volume()
    gz = tmp_path / "ct.nii.gz"
    img = nib.Nifti1Image(arr, np.diag([0.8, 0.8, 1.5, 1.0]))
    img.set_sform(img.affine, code=1)
    nib.save(img, str(gz))
    nrrd_gz = tmp_path / "ct.nrrd"
    nrrd.write(str(nrrd_gz), arr, {"encoding": "gzip", "space": "left-posterior-superior",
                                   "space directions": np.eye(3), "space origin": [0, 0, 0]}, index_order="F")
    tif = tmp_path / "ct.tif"
    tifffile.imwrite(str(tif), np.ascontiguousarray(arr.transpose(2, 1, 0)), compression="zlib")
    from tagcast.io.metaimage import write as write_mha

    mha = tmp_path / "ct.mha"
    write_mha(arr, np.eye(4), mha)                     # zlib-compressed, one file
    return {"nifti": gz, "nrrd": nrrd_gz, "tiff": tif, "metaimage": mha}


@pytest.mark.parametrize("fmt", ["nifti", "nrrd", "tiff", "metaimage"])
def test_compressed_files_report_monotone_progress_to_the_end(tmp_path, fmt, monkeypatch):
    from tagcast.io import metaimage

    monkeypatch.setattr(metaimage, "INFLATE_CHUNK", 1 << 16)   # a small file in several steps
    path = _files(tmp_path)[fmt]
    calls = []
    with reporting(lambda p, done, total: calls.append((p, done, total))):
        got = load_volume(path)
    plain = load_volume(path)                          # no hook: the library's own path
    assert np.array_equal(got.data, plain.data) and np.allclose(got.affine, plain.affine)
    assert len(calls) >= 5
    assert {p for p, _, _ in calls} == {str(path)}
    done = [d for _, d, _ in calls]
    total = calls[-1][2]
    assert done[0] == 0 and done[-1] == total and total > 0
    assert all(b >= a for a, b in zip(done, done[1:]))
    assert len({t for _, _, t in calls}) == 1
    if fmt != "tiff":                                  # bytes of the file (TIFF: pages)
        assert total == path.stat().st_size


def test_without_a_hook_nothing_is_reported_and_uncompressed_files_stay_mapped(tmp_path):
    arr = _volume()
    plain = tmp_path / "ct.nii"
    nib.save(nib.Nifti1Image(arr, np.eye(4)), str(plain))
    calls = []
    with reporting(lambda *a: calls.append(a)):
        vol = load_volume(plain)
    from tagcast.model.volume import file_mapping

    assert calls == []                                 # mapped, not read: nothing to report
    assert file_mapping(vol.data) is not None


@pytest.mark.parametrize("fmt", ["nifti", "nrrd", "tiff", "metaimage"])
def test_the_hook_cancels_a_read_half_way(tmp_path, fmt, monkeypatch):
    from tagcast.io import metaimage

    monkeypatch.setattr(metaimage, "INFLATE_CHUNK", 1 << 16)
    path = _files(tmp_path)[fmt]
    seen = []

    def hook(p, done, total):
        seen.append(done)
        if done > total // 2:
            raise Cancelled()

    with pytest.raises(Cancelled):
        with reporting(hook):
            load_labels(path) if fmt == "tiff" else load_volume(path)
    assert 0 < seen[-1] < (path.stat().st_size if fmt != "tiff" else 60)


def test_stderr_progress_is_silent_for_quick_reads_then_one_updating_line():
    now = [0.0]

    class Tty(io.StringIO):
        def isatty(self):
            return True

    out = Tty()
    show = StderrProgress(out, delay=1.0, clock=lambda: now[0])
    show("/d/ct.nii.gz", 0, 100)
    show("/d/ct.nii.gz", 100, 100)                     # done within a second: nothing
    assert out.getvalue() == ""
    show("/d/big.nii.gz", 0, 100)
    for t, d in ((0.5, 10), (1.2, 30), (1.25, 31), (1.5, 60), (2.0, 100)):
        now[0] = t
        show("/d/big.nii.gz", d, 100)
    text = out.getvalue()
    assert text == "\rtagcast: reading big.nii.gz  30 %\rtagcast: reading big.nii.gz  60 %" \
                   "\rtagcast: reading big.nii.gz 100 %\n"


def test_stderr_progress_in_a_log_writes_a_line_per_quarter():
    now = [0.0]
    out = io.StringIO()
    show = StderrProgress(out, delay=1.0, clock=lambda: now[0])
    show("ct.nrrd", 0, 1000)
    for i in range(1, 11):
        now[0] = 0.3 * i
        show("ct.nrrd", 100 * i, 1000)
    lines = out.getvalue().splitlines()
    assert lines == ["tagcast: reading ct.nrrd 40 %", "tagcast: reading ct.nrrd 50 %",
                     "tagcast: reading ct.nrrd 80 %", "tagcast: reading ct.nrrd 100 %"]


def test_the_cli_shows_reading_progress_on_stderr(tmp_path, capsys, monkeypatch):
    from tagcast.cli.main import main

    path = _files(tmp_path)["nifti"]
    monkeypatch.setattr(StderrProgress, "DELAY", 0.0)   # every read counts as slow
    assert main(["info", str(path)]) == 0
    err = capsys.readouterr().err
    assert "tagcast: reading ct.nii.gz" in err and err.rstrip().endswith("100 %")
    monkeypatch.setattr(StderrProgress, "DELAY", 1.0)
    assert main(["info", str(path)]) == 0
    assert "reading" not in capsys.readouterr().err    # a quick read says nothing


def test_a_dicom_folder_reports_headers_then_slices_and_cancels(tmp_path):
    from tests.io.test_io_samples import coronal_geometry, write_dicom_series

    write_dicom_series(tmp_path / "series", coronal_geometry())
    n_files = len(list((tmp_path / "series").iterdir()))
    calls = []
    with reporting(lambda p, done, total: calls.append((done, total))):
        got = load_volume(tmp_path / "series")
    assert np.array_equal(got.data, load_volume(tmp_path / "series").data)
    done = [d for d, _ in calls]
    assert done[0] == 0 and all(b >= a for a, b in zip(done, done[1:]))
    assert calls[-1][0] == calls[-1][1] == 2 * n_files      # every header, then every slice
    assert len(calls) >= 2 * n_files

    def stop(p, done, total):
        if done > n_files:                                 # headers read, a slice or two in
            raise Cancelled()

    with pytest.raises(Cancelled):
        with reporting(stop):
            load_volume(tmp_path / "series")


def test_stderr_progress_names_the_step_and_times_each_step_on_its_own():
    from tagcast.progress import current_stage, stage

    now = [0.0]
    out = io.StringIO()
    show = StderrProgress(out, delay=1.0, clock=lambda: now[0])
    show("/d/ct.nii", 0, 100)
    now[0] = 0.5
    show("/d/ct.nii", 100, 100)                        # a quick read: nothing
    assert current_stage() == "reading"
    with stage("building level 1 of"):
        assert current_stage() == "building level 1 of"
        show("/d/ct.nii", 0, 1000)                     # same file, next step: its own second
        for i in range(1, 11):
            now[0] = 0.5 + 0.3 * i
            show("/d/ct.nii", 100 * i, 1000)
    assert current_stage() == "reading"
    assert out.getvalue().splitlines() == ["tagcast: building level 1 of ct.nii 40 %",
                                           "tagcast: building level 1 of ct.nii 50 %",
                                           "tagcast: building level 1 of ct.nii 80 %",
                                           "tagcast: building level 1 of ct.nii 100 %"]


def test_a_big_zarr_level_reports_each_chunk_slab_and_cancels_between_them(tmp_path, monkeypatch):
    from tagcast.io import zarr_io
    from tagcast.progress import current_stage

    vol = load_volume(_files(tmp_path)["nifti"])
    folder = tmp_path / "ct.ome.zarr"
    zarr_io.write_ome_zarr(folder, vol, chunks=16, n_levels=1)
    monkeypatch.setattr(zarr_io, "SPILL_BYTES", 0)        # every level goes through the scratch file
    seen = []

    def hook(path, done, total):
        seen.append((current_stage(), path, done, total))

    with reporting(hook):
        got = load_volume(folder)
    assert np.array_equal(got.data, vol.data)
    total = vol.data.size * 2
    assert {s[:2] for s in seen} == {("reading level 0 of", str(folder))}
    done = [s[2] for s in seen]
    assert all(s[3] == total for s in seen) and done[0] == 0 and done[-1] == total
    assert len(done) == 1 + 4 and all(b > a for a, b in zip(done, done[1:]))   # 60 z planes / 16

    def cancel_at_the_second_slab(path, done, total):
        if done > total // 3:
            raise Cancelled()

    with pytest.raises(Cancelled), reporting(cancel_at_the_second_slab):
        load_volume(folder)
