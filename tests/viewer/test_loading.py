"""Opening files from the File tab in the background: progress, Cancel keeps the old scene."""

from __future__ import annotations

import itertools
import os
import threading

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import nibabel as nib
import numpy as np
import pytest
from tagcast.model.state import ViewerState
from tagcast.viewer import loading
from tagcast.viewer.actions import files as files_actions
from tagcast.viewer.actions import scene as scene_actions

from tests.viewer.test_actions import synthetic_scene
from tests.waiting import HANG_S


def _ct_gz(tmp_path, name="other.nii.gz", n=(80, 70, 60)):
    rng = np.random.default_rng(5)
    arr = rng.integers(-1000, 1000, n).astype(np.int16)
    img = nib.Nifti1Image(arr, np.diag([1.0, 1.0, 2.0, 1.0]))
    img.set_sform(img.affine, code=1)
    nib.save(img, str(tmp_path / name))
    return tmp_path / name


@pytest.fixture
def gate(monkeypatch):
    """Holds every read at its first progress report until ``gate.open.set()``; records the
    fractions the job showed."""

    class Gate:
        reached = threading.Event()
        open = threading.Event()
        fractions: list = []

    g = Gate()
    real = loading.LoadJob._progress

    def held(job, path, done, total):
        g.reached.set()
        g.open.wait(10)
        real(job, path, done, total)
        g.fractions.append(job.fraction)

    monkeypatch.setattr(loading.LoadJob, "_progress", held)
    yield g
    g.open.set()


def _scene_state():
    st = ViewerState()
    scene_actions.load_scene(st, *synthetic_scene())
    return st


def test_a_job_reads_with_monotone_progress_and_then_applies(tmp_path, gate, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    path = _ct_gz(tmp_path)
    st = _scene_state()
    old, revision = st.volume, st.volume_revision
    job = loading.start_load(st, "volume", str(path))
    assert gate.reached.wait(HANG_S)
    assert not loading.apply_loaded(st, job) and st.volume is old    # still reading: nothing yet
    gate.open.set()
    assert job.wait(HANG_S) and job.result is not None
    assert len(gate.fractions) > 5 and gate.fractions[-1] == 1.0
    assert all(b >= a for a, b in zip(gate.fractions, gate.fractions[1:]))
    assert loading.apply_loaded(st, job)
    assert st.volume.path == str(path) and st.volume_revision == revision + 1
    assert np.array_equal(st.volume.data, nib.load(str(path)).get_fdata().astype(np.int16))
    assert st.recent[0] == str(path)


def test_cancel_stops_the_read_and_leaves_the_old_scene(tmp_path, gate):
    path = _ct_gz(tmp_path)
    st = _scene_state()
    old_volume, old_labels, revision = st.volume, st.labels, st.volume_revision
    job = loading.start_load(st, "volume", str(path))
    assert gate.reached.wait(HANG_S)
    job.cancel()
    gate.open.set()
    assert job.wait(HANG_S)
    assert job.cancelled and job.result is None and job.error is None
    assert len(gate.fractions) <= 1                    # stopped at the next chunk, not read through
    assert not loading.apply_loaded(st, job)
    assert st.volume is old_volume and st.labels is old_labels and st.volume_revision == revision
    assert not st.history.can_undo and st.error is None


def test_labels_for_a_volume_closed_meanwhile_are_dropped_and_errors_are_one_line(tmp_path):
    from tagcast import io

    st = _scene_state()
    io.write_labels(st.labels, tmp_path / "seg.nii.gz")
    job = loading.start_load(st, "labels", str(tmp_path / "seg.nii.gz"))
    assert job.wait(HANG_S) and job.result is not None
    scene_actions.load_scene(st, *synthetic_scene())         # another volume opened meanwhile
    labels = st.labels
    assert not loading.apply_loaded(st, job) and st.labels is labels
    assert "not applied" in st.status
    (tmp_path / "broken.nii.gz").write_bytes(b"garbage")
    bad = loading.start_load(st, "volume", str(tmp_path / "broken.nii.gz"))
    assert bad.wait(HANG_S) and not loading.apply_loaded(st, bad)
    assert st.error.startswith("open: ") and "broken.nii.gz" in st.error and "\n" not in st.error


def test_the_file_tab_shows_progress_and_cancel_keeps_the_scene(make_ui, tmp_path, gate):
    ui = make_ui((800, 500), tab="File")
    panel = ui.frame_ui.panel
    tab = panel.tabs["File"]
    old_volume, revision = ui.state.volume, ui.state.volume_revision
    panel.paths["volume"] = str(_ct_gz(tmp_path))
    ui.click_widget("open_volume")
    assert gate.reached.wait(HANG_S) and tab.busy() and panel.busy()
    ui.frame()
    assert "open_progress" in panel.rects and "open_cancel" in panel.rects
    ui.click_widget("open_cancel")
    assert tab.cancel_requested and "cancelled" in ui.state.status
    gate.open.set()
    assert tab.wait(ui.state, HANG_S)
    ui.frame()
    assert ui.state.volume is old_volume and ui.state.volume_revision == revision
    assert "open_cancel" not in panel.rects or not tab.busy()


def test_the_file_tab_applies_a_finished_read_on_a_later_frame(make_ui, tmp_path, gate):
    ui = make_ui((800, 500), tab="File")
    panel = ui.frame_ui.panel
    path = _ct_gz(tmp_path)
    panel.paths["volume"] = str(path)
    ui.click_widget("open_volume")
    assert gate.reached.wait(HANG_S)
    gate.open.set()
    panel.tabs["File"].job.wait(HANG_S)
    ui.frame()                                          # the frame's poll applies it
    assert ui.state.volume.path == str(path)
    assert ui.state.volume.data.shape == (80, 70, 60)


def test_a_recent_file_opens_in_the_background_as_what_it_is(make_ui, tmp_path, monkeypatch):
    from tagcast import io

    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    ui = make_ui((800, 500), tab="File")
    panel, st = ui.frame_ui.panel, ui.state
    tab = panel.tabs["File"]
    seg = tmp_path / "seg.nii.gz"
    io.write_labels(st.labels, seg)                       # labels on the open volume's grid
    other = _ct_gz(tmp_path)
    for path, expect in ((seg, "labels"), (other, "volume")):
        st.recent = [str(path)]
        ui.frame()
        before_volume, before_labels = st.volume, st.labels
        ui.click_widget("recent:0")
        assert tab.wait(st, HANG_S)
        if expect == "labels":
            assert st.volume is before_volume and st.labels is not before_labels
            assert st.labels.path == str(seg) and st.history.can_undo
        else:
            assert st.volume.path == str(other) and st.volume.data.shape == (80, 70, 60)


def test_read_path_decides_without_touching_the_state(tmp_path):
    from tagcast import io

    st = _scene_state()
    io.write_labels(st.labels, tmp_path / "seg.nii.gz")
    (tmp_path / "t.json").write_text("{}")
    revision = st.labels_revision
    assert files_actions.read_path(st.volume, tmp_path / "t.json") == ("lut", str(tmp_path / "t.json"))
    kind, labels = files_actions.read_path(st.volume, tmp_path / "seg.nii.gz")
    assert kind == "labels" and np.array_equal(labels.original(), st.labels.original())
    kind, vol = files_actions.read_path(None, tmp_path / "seg.nii.gz")      # nothing open: a volume
    assert kind == "volume" and vol.data.shape == st.volume.data.shape
    assert st.labels_revision == revision


def test_the_viewer_maps_a_cached_coarse_level_copy_on_write(tmp_path, monkeypatch):
    import time

    from tagcast.model import pyramid
    from tagcast.scene_open import open_scene

    monkeypatch.setenv("TAGCAST_PYRAMID_CACHE", str(tmp_path / "cache"))
    x, y, z = np.mgrid[:40, :36, :30]
    lab = ((x - 20) ** 2 + (y - 18) ** 2 + (z - 15) ** 2 < 120).astype(np.uint8)
    paths = []
    for name, arr in (("v.nii", lab.astype(np.int16) * 400 - 200), ("l.nii", lab)):
        img = nib.Nifti1Image(arr, np.eye(4))
        img.set_sform(np.eye(4), code=1)
        nib.save(img, str(tmp_path / name))
        old = time.time() - 60                       # the cache skips files written just now
        os.utime(tmp_path / name, (old, old))
        paths.append(str(tmp_path / name))
    first = open_scene(*paths, budget_mb=0.1)
    assert first.volume.data.shape == (20, 18, 15)
    for name in ("downsample_mean", "downsample_labels", "label_priority"):
        monkeypatch.setattr(pyramid, name, lambda *a, **k: pytest.fail("rebuilt a cached level"))
    again = open_scene(*paths, budget_mb=0.1)
    assert np.array_equal(again.labels.ids, first.labels.ids)
    assert np.array_equal(again.volume.data, first.volume.data)
    ids = again.labels.ids
    assert isinstance(ids, np.memmap) and ids.flags.writeable            # the editor can paint
    assert "pyramid_cache" not in again.labels.metadata                  # no cached occupancy
    ids[0, 0, 0] = 1                                                     # an edit stays here
    third = open_scene(*paths, budget_mb=0.1)
    assert third.labels.ids[0, 0, 0] == first.labels.ids[0, 0, 0] == 0


def _big_nii(tmp_path, monkeypatch, name="v.nii"):
    """A 64³ CT (uncompressed: the read reports nothing) that a 0.1 MB budget shows at level 1;
    the pyramid cache in its own folder, slabs of 4 planes (16 of them)."""
    import time

    from tagcast.model import pyramid

    monkeypatch.setenv("TAGCAST_PYRAMID_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(pyramid, "SLAB_PLANES", 4)
    arr = np.random.default_rng(2).integers(-1000, 1000, (64, 64, 64)).astype(np.int16)
    img = nib.Nifti1Image(arr, np.eye(4))
    img.set_sform(np.eye(4), code=1)
    nib.save(img, str(tmp_path / name))
    old = time.time() - 60                           # the cache skips files written just now
    os.utime(tmp_path / name, (old, old))
    return tmp_path / name


def test_building_a_coarser_level_shows_its_own_progress_to_the_end(tmp_path, monkeypatch):
    path = _big_nii(tmp_path, monkeypatch)
    shown = []
    real = loading.LoadJob._progress

    def watched(job, *report):
        real(job, *report)
        shown.append((job.label, job.fraction))

    monkeypatch.setattr(loading.LoadJob, "_progress", watched)
    st = _scene_state()
    st.gpu_budget_mb = 0.1
    job = loading.start_load(st, "volume", str(path))
    assert job.wait(HANG_S) and job.error is None
    building = [f for label, f in shown if label.startswith("building level 1 of v.nii ")]
    assert len(building) == len(shown) == 1 + 16     # 0, then one report per slab
    assert building[0] == 0.0 and building[-1] == 1.0
    assert all(b > a for a, b in itertools.pairwise(building))
    assert shown[-1][0] == "building level 1 of v.nii 100 %"
    assert loading.apply_loaded(st, job) and st.volume.data.shape == (32, 32, 32)
    assert "level 1" in st.status


def test_cancel_while_a_level_is_built_keeps_the_scene_and_caches_nothing(tmp_path, monkeypatch):
    path = _big_nii(tmp_path, monkeypatch)
    real = loading.LoadJob._progress
    reports = []

    def cancel_at_the_third(job, *report):
        reports.append(report)
        if len(reports) == 3:
            job.cancel()                              # the user's Cancel, between two slabs
        real(job, *report)

    monkeypatch.setattr(loading.LoadJob, "_progress", cancel_at_the_third)
    st = _scene_state()
    st.gpu_budget_mb = 0.1
    old_volume, revision = st.volume, st.volume_revision
    job = loading.start_load(st, "volume", str(path))
    assert job.wait(HANG_S)
    assert job.cancelled and job.result is None and job.error is None
    assert len(reports) == 3                          # stopped there: 2 of 16 slabs built
    assert not loading.apply_loaded(st, job)
    assert st.volume is old_volume and st.volume_revision == revision
    cache = tmp_path / "cache"
    assert not cache.exists() or list(cache.rglob("*")) == []     # no entry, no temporary


def test_the_file_tab_shows_the_level_build_and_cancels_it(make_ui, tmp_path, monkeypatch):
    path = _big_nii(tmp_path, monkeypatch)
    reached, go_on, fractions = threading.Event(), threading.Event(), []
    real = loading.LoadJob._progress

    def held_after_the_first_report(job, *report):
        real(job, *report)                            # raises Cancelled once Cancel was clicked
        fractions.append(job.fraction)
        reached.set()
        go_on.wait(10)

    monkeypatch.setattr(loading.LoadJob, "_progress", held_after_the_first_report)
    ui = make_ui((800, 500), tab="File")
    ui.state.gpu_budget_mb = 0.1
    panel = ui.frame_ui.panel
    tab = panel.tabs["File"]
    old_volume, revision = ui.state.volume, ui.state.volume_revision
    panel.paths["volume"] = str(path)
    ui.click_widget("open_volume")
    assert reached.wait(HANG_S) and tab.busy()            # held at the build's first report
    ui.frame()
    assert "open_progress" in panel.rects and tab.job.label == "building level 1 of v.nii 0 %"
    ui.click_widget("open_cancel")
    go_on.set()
    assert tab.wait(ui.state, HANG_S)
    ui.frame()
    assert ui.state.volume is old_volume and ui.state.volume_revision == revision
    assert fractions == [0.0] and not (tmp_path / "cache").exists()
