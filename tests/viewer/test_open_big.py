"""Big files opened from inside the viewer (File tab, recent files, dropped files) take the
decision ``tagcast view FILE`` takes: a multiscale OME-Zarr over the GPU budget opens coarse
first and refines, another big file opens at the finest level that fits, what fits opens as
before — read in the background, with Cancel, one dropped file after another."""

from __future__ import annotations

import copy
import time

import nibabel as nib
import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.io import load_labels, load_volume
from tagcast.io.zarr_io import labels_path
from tagcast.viewer import loading

from tests.viewer import test_loading, test_window_xvfb
from tests.viewer.test_loading import _ct_gz
from tests.viewer.test_refine_viewer import SHAPE, _budget_mb, _write
from tests.waiting import HANG_S

gate = test_loading.gate                    # fixtures shared with those modules
xvfb_display = test_window_xvfb.xvfb_display
UI_SIZE = (640, 400)
LEVEL1 = (48, 40, 32)
LEVEL2 = (24, 20, 16)


@pytest.fixture(scope="module")
def zarr_image(tmp_path_factory):
    return _write(tmp_path_factory.mktemp("open_big") / "img.ome.zarr")


@pytest.fixture
def small_quick_level(monkeypatch):
    """The first level of a refinement is the coarsest of the 3 (as ``quick_voxels=20_000``)."""
    from tagcast.renderer import refine

    monkeypatch.setattr(refine, "QUICK_VOXELS", 20_000)


def _level1_budget():
    return _budget_mb(int(np.prod(LEVEL1)), 1.5)      # level 1 fits, level 0 does not


def _open_from_file_tab(ui, path, kind="volume"):
    tab = ui.frame_ui.panel.tabs["File"]
    tab.open(ui.state, kind, str(path))
    assert tab.wait(ui.state, HANG_S) and ui.state.error is None, ui.state.error
    return tab


def _refine_to_the_end(ui, ref, limit_s=HANG_S):
    t0 = time.monotonic()
    while ref.active and time.monotonic() - t0 < limit_s:
        ui.frame()
    ui.frame()
    assert ref.done and ref.error is None


def _fresh_pixels(make_ui, path, level, like_state):
    """The 3D view of a fresh viewer showing stored ``level`` with ``like_state``'s look."""
    vol = load_volume(path, level=level)
    lab = load_labels(labels_path(path), like=vol, level=level)
    fresh = make_ui(UI_SIZE, scene=(vol, lab, copy.deepcopy(like_state.lut)))
    fresh.state.settings = like_state.settings
    fresh.state.camera = copy.deepcopy(like_state.camera)
    fresh.frame()
    return fresh.frame_ui.view3d_pixels().copy()


def test_a_zarr_over_the_budget_opens_coarse_first_from_the_file_tab_and_converges(
        make_ui, zarr_image, small_quick_level):
    ui = make_ui(UI_SIZE, tab="File")
    st = ui.state
    st.gpu_budget_mb = _level1_budget()            # as `tagcast view --gpu-budget MB` keeps it
    _open_from_file_tab(ui, zarr_image)
    assert st.volume.data.shape == LEVEL2          # the coarse level, at once
    ui.frame()
    ref = ui.frame_ui.refinement
    assert ref is not None and (ref.plan.coarse, ref.plan.target) == (2, 1)
    assert ui.frame_ui.refinement_text.startswith("level 2 ")   # the coarse level shown
    coarse = ui.frame_ui.view3d_pixels().copy()
    _refine_to_the_end(ui, ref)
    assert st.volume.data.shape == LEVEL1 and st.labels.ids.shape == LEVEL1   # adopted
    assert ui.frame_ui.refinement_text.startswith("level 1 of 0-2")
    refined = ui.frame_ui.view3d_pixels().copy()
    fresh = _fresh_pixels(make_ui, zarr_image, 1, st)
    assert np.array_equal(refined, fresh)
    assert not np.array_equal(coarse, fresh)
    # what the command line gives with that budget: the same level
    from tagcast.scene_open import open_scene

    cli = open_scene(zarr_image, budget_mb=st.gpu_budget_mb, quick_voxels=20_000)
    assert (cli.refinement.plan.coarse, cli.refinement.plan.target) == (2, 1)


def test_a_big_single_resolution_file_opens_at_the_finest_level_that_fits(make_ui, tmp_path):
    path = _ct_gz(tmp_path, "big.nii.gz", n=(64, 64, 64))
    ui = make_ui(UI_SIZE, tab="File")
    st = ui.state
    st.gpu_budget_mb = 64 ** 3 * 2 / 2 ** 20 / 2        # half of what level 0's intensity needs
    _open_from_file_tab(ui, path)
    ui.frame()
    assert st.volume.data.shape == (32, 32, 32)
    assert st.status.startswith("level 1 (32×32×32)") and "--gpu-budget" in st.status
    assert ui.frame_ui.refinement is None
    assert ui.frame_ui.refinement_text == "level 1 (the finest that fits the GPU budget)"


def test_a_file_that_fits_opens_as_before(make_ui, tmp_path):
    path = _ct_gz(tmp_path, "small.nii.gz", n=(40, 36, 30))
    ui = make_ui(UI_SIZE, tab="File")
    st = ui.state
    _open_from_file_tab(ui, path)
    ui.frame()
    assert st.status == "opened small.nii.gz"
    assert ui.frame_ui.refinement is None and ui.frame_ui.refinement_text == ""
    expected = load_volume(str(path))
    assert np.array_equal(st.volume.data, expected.data) and np.allclose(st.volume.affine, expected.affine)
    # the same picture as a viewer given the file directly
    fresh = make_ui(UI_SIZE, scene=(expected, None, copy.deepcopy(st.lut)))
    fresh.state.settings = st.settings
    fresh.state.camera = copy.deepcopy(st.camera)
    fresh.frame()
    assert np.array_equal(ui.frame_ui.view3d_pixels(), fresh.frame_ui.view3d_pixels())


def test_cancel_mid_read_keeps_the_old_scene_and_its_look(make_ui, tmp_path, gate):
    ui = make_ui(UI_SIZE, tab="File")
    st = ui.state
    st.gpu_budget_mb = 0.05                      # would open coarse: nothing of it may show
    old_volume, revision = st.volume, st.volume_revision
    before = ui.frame_ui.view3d_pixels().copy()
    tab = ui.frame_ui.panel.tabs["File"]
    tab.open(st, "volume", str(_ct_gz(tmp_path, n=(64, 64, 64))))
    assert gate.reached.wait(HANG_S) and tab.busy()
    tab.cancel(st)
    gate.open.set()
    assert tab.wait(st, HANG_S)
    ui.frame()
    assert st.volume is old_volume and st.volume_revision == revision and st.opened_scene is None
    assert ui.frame_ui.refinement is None and ui.frame_ui.refinement_text == ""
    assert np.array_equal(ui.frame_ui.view3d_pixels(), before)


def test_opening_another_file_while_refining_stops_the_refinement(make_ui, zarr_image, tmp_path,
                                                                  small_quick_level):
    ui = make_ui(UI_SIZE, tab="File")
    st = ui.state
    st.gpu_budget_mb = _budget_mb(int(np.prod(SHAPE)))        # refines 2 -> 0
    _open_from_file_tab(ui, zarr_image)
    for _ in range(3):
        ui.frame()
    first = ui.frame_ui.refinement
    assert first is not None and first.reader_started and not first.done
    # another file: the refinement's reader ends, the new scene is shown plainly
    path = _ct_gz(tmp_path, "next.nii.gz", n=(40, 36, 30))
    _open_from_file_tab(ui, path)
    ui.frame()
    assert not first.reader_alive and ui.frame_ui.refinement is None
    assert st.volume.path == str(path) and ui.frame_ui.refinement_text == ""
    assert ui.frame_ui.renderer.volume is st.volume
    # and the zarr again, while nothing refines: a new refinement of its own
    _open_from_file_tab(ui, zarr_image)
    ui.frame()
    again = ui.frame_ui.refinement
    assert again is not None and again is not first
    _refine_to_the_end(ui, again)
    assert st.volume.data.shape == SHAPE


def test_a_recent_zarr_is_not_read_whole_to_decide_what_it_is(zarr_image, monkeypatch):
    from tagcast.io import zarr_io

    real = zarr_io.read

    def no_full_level(path, *, level=0):
        assert level > 0, "level 0 of a multiscale image read whole"
        return real(path, level=level)

    monkeypatch.setattr(zarr_io, "read", no_full_level)
    kind, opened = loading.read_scene_path(None, zarr_image, budget_mb=_level1_budget(),
                                           quick_voxels=20_000)
    assert kind == "volume" and opened.volume.data.shape == LEVEL2 and opened.refinement is not None


def test_dropped_files_are_read_in_the_background_one_after_another(make_ui, tmp_path, gate):
    ct = _ct_gz(tmp_path, "dropped.nii.gz", n=(40, 36, 30))
    lab = np.zeros((40, 36, 30), np.uint8)
    lab[10:20, 10:20, 10:20] = 4
    img = nib.Nifti1Image(lab, nib.load(str(ct)).affine)
    img.set_sform(img.affine, code=1)
    nib.save(img, str(tmp_path / "dropped_labels.nii.gz"))
    ui = make_ui(UI_SIZE, tab="File")
    st = ui.state
    old_volume = st.volume
    tab = ui.frame_ui.panel.tabs["File"]
    tab.drop([str(ct), str(tmp_path / "dropped_labels.nii.gz")])   # what the glfw callback calls
    ui.frame()
    assert gate.reached.wait(HANG_S)
    ui.frame()                           # the UI goes on drawing while the first file is read
    assert tab.busy() and st.volume is old_volume and tab.job.path == str(ct)
    assert "open_progress" in ui.frame_ui.panel.rects and "open_cancel" in ui.frame_ui.panel.rects
    gate.open.set()
    assert tab.wait(st, HANG_S)
    ui.frame()
    assert st.volume.path == str(ct) and st.labels is not None
    assert st.labels.path == str(tmp_path / "dropped_labels.nii.gz")
    assert {int(v) for v in st.labels.values} == {0, 4} and not tab.dropped


def test_cancel_also_drops_the_files_not_read_yet(make_ui, tmp_path, gate):
    ui = make_ui(UI_SIZE, tab="File")
    st = ui.state
    old_volume = st.volume
    tab = ui.frame_ui.panel.tabs["File"]
    tab.drop([str(_ct_gz(tmp_path, "a.nii.gz")), str(_ct_gz(tmp_path, "b.nii.gz"))])
    ui.frame()
    assert gate.reached.wait(HANG_S)
    tab.cancel(st)
    assert "1 more dropped" in st.status
    gate.open.set()
    assert tab.wait(st, HANG_S)
    ui.frame()
    assert st.volume is old_volume and not tab.dropped


DROP_SCRIPT = r"""
import json, sys, threading, time
from tagcast.viewer import loading
from tagcast.viewer.actions import scene as scene_actions
from tagcast.model.state import ViewerState
from tagcast.viewer.window import ViewerWindow
from tests.viewer.test_actions import synthetic_scene

st = ViewerState()
scene_actions.load_scene(st, *synthetic_scene())
w = ViewerWindow(st, (640, 400), visible=False)
threads = []                              # the threads the file is read on
real_work = loading.LoadJob._work
loading.LoadJob._work = lambda job: threads.append(threading.current_thread().name) or real_work(job)
w.drop_files([sys.argv[1]])               # what the glfw drop callback calls
tab = w.frame_ui.panel.tabs["File"]
w.frame()
t0 = time.monotonic()
while (tab.job is not None or tab.dropped) and time.monotonic() - t0 < 600:  # a hang guard
    w.frame()
w.frame()
print(json.dumps({"read_on": threads, "path": st.volume.path,
                  "shape": list(st.volume.data.shape), "error": st.error}))
w.close()
"""


def test_a_file_dropped_on_the_real_window_is_read_by_the_job(xvfb_display, tmp_path):
    import json
    import os
    import subprocess
    import sys

    from tests.conftest import REPO

    path = _ct_gz(tmp_path, "dropped.nii.gz", n=(40, 36, 30))
    env = dict(os.environ, DISPLAY=xvfb_display, XDG_CONFIG_HOME=str(tmp_path / "cfg"),
               PYTHONPATH=str(REPO))
    env.pop("WAYLAND_DISPLAY", None)
    env.pop("PYOPENGL_PLATFORM", None)
    res = subprocess.run([sys.executable, "-c", DROP_SCRIPT, str(path)], cwd=REPO, env=env,
                         capture_output=True, text=True, timeout=HANG_S, check=False)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out == {"read_on": ["tagcast-open"], "path": str(path), "shape": [40, 36, 30], "error": None}


def test_view_keeps_its_gpu_budget_for_files_opened_later(monkeypatch, tmp_path):
    from types import SimpleNamespace

    from tagcast.cli import main as cli
    from tagcast.cli.commands import view

    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "cfg"))
    kept = []

    def fake_window(state, size, *, scripted):
        kept.append(state.gpu_budget_mb)
        return SimpleNamespace(frame_ui=SimpleNamespace(), run=lambda *a: 0)

    monkeypatch.setattr(view, "_window", fake_window)
    assert cli.main(["view", "--demo", "--demo-size", "16", "--frames", "1", "--gpu-budget", "37"]) == 0
    assert cli.main(["view", "--demo", "--demo-size", "16", "--frames", "1"]) == 0
    assert kept == [37.0, None]


def test_zarr_labels_opened_for_a_coarse_level_are_read_at_that_level(make_ui, zarr_image,
                                                                      small_quick_level):
    ui = make_ui(UI_SIZE, tab="File")
    st = ui.state
    st.gpu_budget_mb = _level1_budget()
    _open_from_file_tab(ui, zarr_image)
    ui.frame()
    assert st.volume.data.shape == LEVEL2
    _open_from_file_tab(ui, labels_path(zarr_image), kind="labels")
    assert st.labels.ids.shape == LEVEL2 and st.labels.metadata.get("zarr_level") == 2
    expected = load_labels(labels_path(zarr_image), like=st.volume, level=2)
    assert np.array_equal(st.labels.ids, expected.ids)
    ui.frame()
    assert not ui.frame_ui.refining         # a label change stops the refinement, the scene stays


@pytest.mark.parametrize("how", ["open labels", "drop"])
def test_labels_for_a_big_file_shown_coarser_come_at_its_level(make_ui, tmp_path, how):
    from tagcast.model.pyramid import volume_at_level

    path = _ct_gz(tmp_path, "big.nii.gz", n=(64, 64, 64))
    lab = np.zeros((64, 64, 64), np.uint8)
    lab[10:40, 12:30, 20:50] = 2
    lab[30, 30, :] = 7                                   # a one-voxel rod the rule keeps
    img = nib.Nifti1Image(lab, nib.load(str(path)).affine)
    img.set_sform(img.affine, code=1)
    lab_path = tmp_path / "big_labels.nii.gz"
    nib.save(img, str(lab_path))
    ui = make_ui(UI_SIZE, tab="File")
    st = ui.state
    st.gpu_budget_mb = 64 ** 3 * 2 / 2 ** 20 / 2
    _open_from_file_tab(ui, path)
    assert st.volume.data.shape == (32, 32, 32)
    if how == "drop":
        tab = ui.frame_ui.panel.tabs["File"]
        tab.drop([str(lab_path)])
        ui.frame()
        assert tab.wait(st, HANG_S) and st.error is None, st.error
    else:
        _open_from_file_tab(ui, lab_path, kind="labels")
    full = load_volume(str(path))
    expected = volume_at_level(full, load_labels(str(lab_path), like=full), 1)[1]
    assert st.labels.ids.shape == (32, 32, 32) and np.array_equal(st.labels.ids, expected.ids)
    assert 7 in {int(v) for v in st.labels.values}
    ui.frame()
    assert ui.frame_ui.renderer.labels is st.labels


def test_a_bad_file_opened_while_refining_leaves_the_scene_and_its_refinement(make_ui, zarr_image,
                                                                              tmp_path, small_quick_level):
    bad = tmp_path / "bad.ome.zarr"
    bad.mkdir()
    (bad / "zarr.json").write_text("{ not json")
    ui = make_ui(UI_SIZE, tab="File")
    st = ui.state
    st.gpu_budget_mb = _level1_budget()
    _open_from_file_tab(ui, zarr_image)
    ui.frame()
    ref, shown = ui.frame_ui.refinement, st.volume
    tab = ui.frame_ui.panel.tabs["File"]
    tab.open(st, "volume", str(bad))
    assert tab.wait(st, HANG_S)
    assert st.error is not None and "bad.ome.zarr" in st.error and "\n" not in st.error
    assert st.volume is shown and ui.frame_ui.refinement is ref
    st.error = None
    _refine_to_the_end(ui, ref)                 # the refinement goes on to its level
    assert st.volume.data.shape == LEVEL1


def test_cancel_while_an_ome_zarr_is_read_keeps_the_old_scene(make_ui, zarr_image, gate,
                                                               small_quick_level):
    ui = make_ui(UI_SIZE, tab="File")
    st = ui.state
    st.gpu_budget_mb = _level1_budget()
    old_volume, revision = st.volume, st.volume_revision
    tab = ui.frame_ui.panel.tabs["File"]
    tab.open(st, "volume", str(zarr_image))
    assert gate.reached.wait(HANG_S) and tab.busy()       # held at the zarr open's first step
    ui.frame()
    assert "open_progress" in ui.frame_ui.panel.rects
    tab.cancel(st)
    gate.open.set()
    assert tab.wait(st, HANG_S) and tab.job is None
    ui.frame()
    assert st.volume is old_volume and st.volume_revision == revision and st.error is None
    assert ui.frame_ui.refinement is None and ui.frame_ui.refinement_text == ""


def test_a_zarr_picked_by_its_metadata_file_opens_the_folder(make_ui, zarr_image, small_quick_level):
    meta = next(p for p in (zarr_image / n for n in ("zarr.json", ".zgroup")) if p.is_file())
    ui = make_ui(UI_SIZE, tab="File")
    st = ui.state
    st.gpu_budget_mb = _level1_budget()
    _open_from_file_tab(ui, meta)                  # what a file dialog returns
    ui.frame()
    assert st.volume.data.shape == LEVEL2 and st.volume.path == str(zarr_image)
    assert st.recent[0] == str(zarr_image) and ui.frame_ui.refinement is not None
