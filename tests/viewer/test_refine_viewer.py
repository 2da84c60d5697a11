"""Coarse-first refinement of a multiscale OME-Zarr in the viewer (scene_open, viewer.refining):
the coarse frame first, convergence to a fresh render of the target level, the budget, closing
while loading, the indicator, and a label edit or a new scene stopping it cleanly."""

from __future__ import annotations

import copy
import time

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.io import load_labels, load_volume  # noqa: E402
from tagcast.io.zarr_io import labels_path, write_ome_zarr  # noqa: E402
from tagcast.model.labels import labels_from_array  # noqa: E402
from tagcast.model.state import ViewerState  # noqa: E402
from tagcast.model.volume import Volume  # noqa: E402
from tagcast.viewer.actions import render_settings
from tagcast.viewer.actions import scene as scene_actions
from tagcast.viewer.frame import ViewerFrame  # noqa: E402
from tagcast.scene_open import open_scene  # noqa: E402
from tests.waiting import HANG_S

SHAPE = (96, 80, 64)
SIZE = (96, 96)


def _write(folder, *, chunks=32):
    x, y, z = np.meshgrid(*[np.linspace(-1, 1, n) for n in SHAPE], indexing="ij")
    lab = np.zeros(SHAPE, np.uint8)
    lab[x ** 2 + y ** 2 + z ** 2 < 0.6] = 3
    lab[(x - 0.3) ** 2 + y ** 2 < 0.02] = 9               # a thin rod through the ball
    lab[(x + 0.6) ** 2 + (y + 0.5) ** 2 + z ** 2 < 0.03] = 5
    data = (lab.astype(np.int16) * 200 + (x * 300).astype(np.int16) + (z * 40).astype(np.int16))
    data[60:70, 10:20, 5:9] = 2500                         # a bright spot coarse levels average away
    aff = np.diag([0.8, 0.8, 1.0, 1.0])
    aff[:3, 3] = [-30.0, -20.0, 5.0]
    vol = Volume(data, (0.8, 0.8, 1.0), aff, path="ct.nii")
    labels = labels_from_array(lab, affine=aff, spacing=(0.8, 0.8, 1.0))
    write_ome_zarr(folder, vol, labels, chunks=chunks, n_levels=3)
    return folder


@pytest.fixture(scope="module")
def zarr_image(tmp_path_factory):
    return _write(tmp_path_factory.mktemp("refine") / "img.ome.zarr")


def _frame(gl_ctx, opened, *, shading=False, mode=None):
    st = ViewerState()
    scene_actions.show_opened(st, opened)          # as tagcast view and the File tab hand it over
    render_settings.set_setting(st, shading=shading)
    if mode:
        render_settings.set_setting(st, mode=mode)
    frame = ViewerFrame(gl_ctx, st)
    frame.refiner.take_opened(st)                  # what the first frame does
    return frame, st


def _run_until_done(frame, limit_s=HANG_S):
    t0 = time.monotonic()
    seen = []
    while frame.refinement.active and time.monotonic() - t0 < limit_s:
        frame.render_3d(SIZE)
        seen.append(frame.renderer.textures.gpu_bytes())
        time.sleep(0.002)
    frame.render_3d(SIZE)
    return seen


def _fresh_pixels(gl_ctx, path, level, like_state):
    vol = load_volume(path, level=level)
    lab = load_labels(labels_path(path), like=vol, level=level)
    st = ViewerState()
    scene_actions.load_scene(st, vol, lab, copy.deepcopy(like_state.lut))
    st.settings = like_state.settings
    st.camera = copy.deepcopy(like_state.camera)
    frame = ViewerFrame(gl_ctx, st)
    try:
        frame.render_3d(SIZE)
        return frame.view3d_pixels().copy()
    finally:
        frame.release()


BYTES_PER_VOXEL = 5     # R16 intensity + R8UI IDs + RG8 (octahedral) normals


def _budget_mb(level_voxels, factor=1.3):
    return level_voxels * BYTES_PER_VOXEL * factor / 2 ** 20


@pytest.mark.parametrize("shading,mode", [(False, None), (True, None), (False, "snap"),
                                          (False, "baseline")])
def test_refinement_converges_to_a_fresh_render_of_the_target_level(gl_ctx, zarr_image, shading, mode):
    opened = open_scene(zarr_image, budget_mb=_budget_mb(np.prod(SHAPE)), quick_voxels=20_000)
    ref = opened.refinement
    assert ref is not None and (ref.plan.coarse, ref.plan.target) == (2, 0)
    frame, st = _frame(gl_ctx, opened, shading=shading, mode=mode)
    try:
        frame.render_3d(SIZE)
        coarse = frame.view3d_pixels().copy()
        _run_until_done(frame)
        assert ref.done and ref.error is None
        assert st.volume.data.shape == SHAPE and st.labels.ids.shape == SHAPE   # the state adopted it
        refined = frame.view3d_pixels().copy()
        fresh = _fresh_pixels(gl_ctx, zarr_image, 0, st)
        assert np.array_equal(refined, fresh)
        assert not np.array_equal(coarse, fresh)          # refining changed the picture
    finally:
        frame.release()


def test_a_coarser_target_when_the_budget_is_smaller(gl_ctx, zarr_image):
    level1 = int(np.prod([48, 40, 32]))
    budget = _budget_mb(level1, 1.5)
    opened = open_scene(zarr_image, budget_mb=budget, quick_voxels=20_000)
    ref = opened.refinement
    assert (ref.plan.coarse, ref.plan.target) == (2, 1)
    frame, st = _frame(gl_ctx, opened, shading=True)
    try:
        seen = _run_until_done(frame)
        assert ref.done
        assert max(seen) <= budget * 2 ** 20               # GL memory, counted on the textures
        assert frame.renderer.textures.gpu_bytes(("intensity", "ids", "normals")) == \
            level1 * BYTES_PER_VOXEL
        assert np.array_equal(frame.view3d_pixels(), _fresh_pixels(gl_ctx, zarr_image, 1, st))
        assert "level 1 of 0-2" in ref.status_text()
    finally:
        frame.release()


def test_the_coarse_frame_comes_before_the_target_is_read(gl_ctx, zarr_image):
    opened = open_scene(zarr_image, budget_mb=_budget_mb(np.prod(SHAPE)), quick_voxels=20_000)
    ref = opened.refinement
    frame, st = _frame(gl_ctx, opened)
    try:
        frame.render_3d(SIZE)
        assert frame.renders == 1 and frame.view3d_pixels()[..., :3].any()
        assert ref.reader.blocks_read == 0 and not ref.reader_started   # nothing of level 0 read
        assert frame.renderer.volume.data.shape == (24, 20, 16)
        assert "level 2 of 0-2, 0 %" in ref.status_text()
    finally:
        frame.release()


def test_closing_while_loading_stops_the_reader(gl_ctx, zarr_image):
    opened = open_scene(zarr_image, budget_mb=_budget_mb(np.prod(SHAPE)), quick_voxels=20_000)
    ref = opened.refinement
    frame, st = _frame(gl_ctx, opened)
    frame.render_3d(SIZE)
    frame.render_3d(SIZE)        # the reader starts
    assert ref.reader_started
    frame.release()
    assert not ref.reader_alive and not ref.done
    assert frame.renderer is None


def test_a_label_edit_while_refining_stops_it_and_shows_the_state(gl_ctx, zarr_image):
    opened = open_scene(zarr_image, budget_mb=_budget_mb(np.prod(SHAPE)), quick_voxels=20_000)
    ref = opened.refinement
    frame, st = _frame(gl_ctx, opened)
    try:
        for _ in range(3):
            frame.render_3d(SIZE)
        st.labels.ids[...] = 0                   # an edit of the (coarse) state's labels
        st.labels_revision += 1
        frame.render_3d(SIZE)
        assert not ref.active and not ref.reader_alive
        assert frame.renderer.labels.ids.shape == st.labels.ids.shape == (24, 20, 16)
        # what the state holds: no labelled voxel, so the frame shows the scan untagged
        assert st.effective_settings().mode == "baseline" and frame.view3d_pixels()[..., :3].any()
    finally:
        frame.release()


def test_a_camera_move_reorders_the_blocks_near_to_far(gl_ctx, zarr_image):
    opened = open_scene(zarr_image, budget_mb=_budget_mb(np.prod(SHAPE)), quick_voxels=20_000)
    ref = opened.refinement
    frame, st = _frame(gl_ctx, opened)
    try:
        while not ref.uploaded:
            frame.render_3d(SIZE)
            time.sleep(0.002)
        first = list(ref._order)
        st.camera.orbit(180.0, 0.0)
        frame.render_3d(SIZE)
        assert list(ref._order) != first
        eye = st.camera.eye()
        centres = (ref.boxes[:, ::2] + ref.boxes[:, 1::2] - 1) / 2
        world = np.c_[centres, np.ones(len(centres))] @ ref.volume.affine.T
        d = np.linalg.norm(world[:, :3] - eye, axis=1)
        vis = [i for i in ref._order if ref.visible[i]]
        assert np.all(np.diff(d[vis]) >= -1e-9)          # visible blocks nearest first
    finally:
        frame.release()


def test_the_indicator_is_drawn_in_the_headless_ui(gl_ctx, zarr_image, tmp_path, monkeypatch):
    from tagcast.viewer.headless_ui import HeadlessUI

    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    opened = open_scene(zarr_image, budget_mb=_budget_mb(np.prod(SHAPE)), quick_voxels=20_000)
    st = ViewerState()
    scene_actions.show_opened(st, opened)
    ui = HeadlessUI(st, (640, 400), ctx=gl_ctx)
    try:
        ui.frame()
        assert ui.frame_ui.refinement_text.startswith("level 2 of 0-2")
        t0 = time.monotonic()
        while opened.refinement.active and time.monotonic() - t0 < HANG_S:
            ui.frame()
        ui.frame()
        assert ui.frame_ui.refinement_text == "level 0 of 0-2 (full resolution)"
        assert st.volume.data.shape == SHAPE
    finally:
        ui.release()


def test_a_volume_that_fits_opens_as_today(zarr_image):
    opened = open_scene(zarr_image, budget_mb=_budget_mb(np.prod(SHAPE)))
    assert opened.refinement is None and opened.note == ""
    assert np.array_equal(opened.volume.data, load_volume(zarr_image).data)


def _level0_path(group) -> str:
    """The folder name of a multiscale group's finest level ("s0"; "0" from ome-zarr 0.12)."""
    import zarr

    attrs = dict(zarr.open_group(str(group), mode="r").attrs)
    return attrs.get("ome", attrs)["multiscales"][0]["datasets"][0]["path"]


def _damaged_copy(src, dst, how):
    import shutil

    shutil.copytree(src, dst)
    chunks = sorted(p for p in (dst / _level0_path(dst)).rglob("*")
                    if p.is_file() and p.name not in ("zarr.json", ".zarray", ".zattrs"))
    victim = chunks[len(chunks) // 2]
    if how == "corrupt":
        victim.write_bytes(b"not a chunk")
    else:
        victim.unlink()
    return dst


def test_a_corrupt_chunk_stops_the_refinement_with_one_clear_line(gl_ctx, zarr_image, tmp_path):
    path = _damaged_copy(zarr_image, tmp_path / "bad.ome.zarr", "corrupt")
    opened = open_scene(path, budget_mb=_budget_mb(np.prod(SHAPE)), quick_voxels=20_000)
    frame, st = _frame(gl_ctx, opened)
    try:
        t0 = time.monotonic()
        while opened.refinement.active and time.monotonic() - t0 < HANG_S:
            frame.render_3d(SIZE)
        assert st.error.startswith("refinement stopped: ") and "a chunk is corrupt" in st.error
        assert "\n" not in st.error and not opened.refinement.reader_alive
        assert "stopped" in opened.refinement.status_text()
        st.camera.orbit(30.0, 0.0)
        assert frame.render_3d(SIZE) is not None          # the viewer goes on drawing
    finally:
        frame.release()


def test_absent_chunks_are_said_in_the_status(gl_ctx, zarr_image, tmp_path):
    path = _damaged_copy(zarr_image, tmp_path / "holes.ome.zarr", "missing")
    opened = open_scene(path, budget_mb=_budget_mb(np.prod(SHAPE)), quick_voxels=20_000)
    frame, st = _frame(gl_ctx, opened)
    try:
        for _ in range(3):
            frame.render_3d(SIZE)
        assert "chunks are absent" in st.status
        _run_until_done(frame)
        assert opened.refinement.done and st.error is None
    finally:
        frame.release()


def test_view_on_the_command_line_honours_gpu_budget(zarr_image, tmp_path):
    import json
    import os
    import subprocess
    import sys

    from tests.conftest import REPO

    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    stats = tmp_path / "s.json"
    budget = f"{_budget_mb(np.prod([48, 40, 32]), 1.5):.3f}"
    res = subprocess.run([sys.executable, "-m", "tagcast", "view", str(zarr_image), "--gpu-budget", budget,
                          "--no-brick-cache", "--frames", "3", "--size", "640x400", "--stats", str(stats)],
                         cwd=REPO, capture_output=True, text=True, timeout=HANG_S, env=env)
    assert res.returncode == 0, res.stderr
    d = json.loads(stats.read_text())
    assert d["first_frame_since_launch_s"] > 0             # reported (its size is a benchmark's business)
    assert d["refinement"] == "level 1 of 0-2 (the finest that fits the GPU budget)"
    bad = subprocess.run([sys.executable, "-m", "tagcast", "view", str(zarr_image), "--gpu-budget", "0",
                          "--frames", "1"], cwd=REPO, capture_output=True, text=True, timeout=HANG_S, env=env)
    assert bad.returncode == 2 and bad.stderr.strip().startswith("tagcast: error:")
    assert "--gpu-budget" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


def test_the_indicator_goes_when_another_scene_is_opened(gl_ctx, zarr_image):
    from tests.viewer.test_actions import synthetic_scene

    opened = open_scene(zarr_image, budget_mb=_budget_mb(np.prod(SHAPE)), quick_voxels=20_000)
    frame, st = _frame(gl_ctx, opened)
    try:
        frame.render_3d(SIZE)
        frame.render_3d(SIZE)
        assert frame.refiner.indicator(st).startswith("level 2")
        scene_actions.load_scene(st, *synthetic_scene())
        frame.render_3d(SIZE)
        assert frame.refiner.indicator(st) == "" and not opened.refinement.reader_alive
        frame.refiner.level_indicator = (st.volume, "level 1 (the finest that fits the GPU budget)")
        assert frame.refiner.indicator(st).startswith("level 1")
    finally:
        frame.release()


def test_labels_in_another_format_open_the_pair_at_full_resolution(zarr_image, tmp_path):
    from tagcast.io.writers import write_labels

    full = load_labels(labels_path(zarr_image), like=load_volume(zarr_image))
    nii = write_labels(full, tmp_path / "seg.nii.gz")
    opened = open_scene(zarr_image, nii, budget_mb=_budget_mb(np.prod(SHAPE)), quick_voxels=20_000)
    assert opened.refinement is None and opened.volume.data.shape == SHAPE
    assert np.array_equal(opened.labels.original(), full.original())
    small = open_scene(zarr_image, nii, budget_mb=_budget_mb(np.prod([48, 40, 32]), 1.5))
    assert small.volume.data.shape == (48, 40, 32) and "level 1" in small.indicator


def test_labels_whose_levels_disagree_with_the_image_fail_cleanly(zarr_image, tmp_path):
    import shutil

    import zarr
    from tagcast.errors import TagcastError

    bad = tmp_path / "mixed.ome.zarr"
    shutil.copytree(zarr_image, bad)
    lab = zarr.open_group(str(bad / "labels" / "labels"), mode="r+")
    level0 = _level0_path(bad / "labels" / "labels")
    del lab[level0]
    lab.create_array(level0, shape=(64, 80, 90), dtype="u1", chunks=(32, 32, 32))   # not the image's
    with pytest.raises(TagcastError, match="levels of inconsistent shape"):
        open_scene(bad, budget_mb=_budget_mb(np.prod(SHAPE)), quick_voxels=20_000)


def test_many_labels_are_planned_with_two_byte_ids(gl_ctx, tmp_path):
    shape = (64, 48, 32)
    lab = (np.arange(np.prod(shape)).reshape(shape) // 97 % 300).astype(np.uint16)   # 300 objects
    aff = np.eye(4)
    vol = Volume(lab.astype(np.int16), (1.0, 1.0, 1.0), aff, path="ct.nii")
    write_ome_zarr(tmp_path / "many.ome.zarr", vol, labels_from_array(lab, affine=aff, spacing=(1, 1, 1)),
                   chunks=16, n_levels=3)
    budget = int(np.prod(shape)) * 5.5      # level 0 fits with 1-byte IDs (5 B/voxel), not with 2 (6)
    opened = open_scene(tmp_path / "many.ome.zarr", budget_mb=budget / 2 ** 20, quick_voxels=5000)
    plan = opened.refinement.plan if opened.refinement is not None else None
    assert plan is not None and plan.target == 1     # with 1-byte IDs level 0 would have "fitted"
    frame, st = _frame(gl_ctx, opened)
    try:
        seen = _run_until_done(frame)
        assert opened.refinement.done and frame.renderer.labels.ids.dtype == np.uint16
        assert max(seen) <= budget
    finally:
        frame.release()


@pytest.mark.parametrize("factor,final_staged", [(2.0, True), (1.3, False)])
def test_the_switch_of_level_is_staged_over_frames_within_the_budget(gl_ctx, zarr_image, monkeypatch,
                                                                      factor, final_staged):
    """The target-shaped textures are filled slab by slab over frames while the coarse level
    keeps drawing (one slab a frame here); the exact-range intensity is staged too when a second
    intensity texture fits the budget, else written at once; the GPU budget holds at every
    frame and the picture ends equal to a fresh render."""
    from tagcast.renderer import staging, textures

    monkeypatch.setattr(textures, "STAGE_SLAB_VOXELS", SHAPE[0] * SHAPE[1] * 8)   # 8 slabs a texture
    one_slab = staging.StagedVolume.step
    monkeypatch.setattr(staging.StagedVolume, "step", lambda self, ms=None: one_slab(self, 0.0))
    budget = _budget_mb(np.prod(SHAPE), factor)
    opened = open_scene(zarr_image, budget_mb=budget, quick_voxels=20_000)
    ref = opened.refinement
    frame, st = _frame(gl_ctx, opened, shading=True)
    stages, seen = [], []
    try:
        t0 = time.monotonic()
        while ref.active and time.monotonic() - t0 < HANG_S:
            frame.render_3d(SIZE)
            stages.append(ref.staging)
            seen.append(frame.renderer.textures.gpu_bytes())
            if ref.staging == "target":       # the coarse level is what is drawn meanwhile
                assert frame.renderer.volume is opened.volume and not ref.uploaded
            time.sleep(0.002)
        frame.render_3d(SIZE)
        assert ref.done and ref.error is None
        assert stages.count("target") >= 6              # 8 slabs: the first and last share frames
        assert (stages.count("exact range") >= 6) is final_staged
        assert max(seen) <= budget * 2 ** 20
        assert not frame.renderer.textures.staged
        assert np.array_equal(frame.view3d_pixels(), _fresh_pixels(gl_ctx, zarr_image, 0, st))
    finally:
        frame.release()


def test_closing_while_staging_frees_the_staged_textures(gl_ctx, zarr_image, monkeypatch):
    from tagcast.renderer import staging, textures

    monkeypatch.setattr(textures, "STAGE_SLAB_VOXELS", SHAPE[0] * SHAPE[1] * 4)
    one_slab = staging.StagedVolume.step
    monkeypatch.setattr(staging.StagedVolume, "step", lambda self, ms=None: one_slab(self, 0.0))
    opened = open_scene(zarr_image, budget_mb=_budget_mb(np.prod(SHAPE)), quick_voxels=20_000)
    ref = opened.refinement
    frame, st = _frame(gl_ctx, opened)
    try:
        t0 = time.monotonic()
        while ref.staging != "target" and time.monotonic() - t0 < HANG_S:
            frame.render_3d(SIZE)
            time.sleep(0.002)
        held = frame.renderer.textures.gpu_bytes()
        assert ref.staging == "target" and frame.renderer.textures.staged
        ref.cancel()
        assert not frame.renderer.textures.staged and ref.staging is None
        assert frame.renderer.textures.gpu_bytes() < held and not ref.reader_alive
    finally:
        frame.release()


def test_a_shaded_frame_rebuilds_each_blocks_normals_in_the_pump(gl_ctx, zarr_image):
    """With shading the pump rebuilds the normals of the blocks it wrote (inside its time
    budget), so the next draw does not — its time, the next frame's budget, stays the draw's."""
    opened = open_scene(zarr_image, budget_mb=_budget_mb(np.prod(SHAPE)), quick_voxels=20_000)
    ref = opened.refinement
    ref.apply_ms = 0.0   # one block per pump, however fast the machine: several pumps write
    frame, st = _frame(gl_ctx, opened, shading=True)
    try:
        t0 = time.monotonic()
        while not ref.uploaded and time.monotonic() - t0 < HANG_S:
            frame.render_3d(SIZE)
            time.sleep(0.002)
        r = frame.renderer
        flags = []
        while ref.active and not ref.resident.all() and time.monotonic() - t0 < HANG_S:
            before = int(ref.resident.sum())
            shaded = bool(len(flags) % 2)
            ref.pump(r, st.camera, st.lut, normals=shaded)
            if int(ref.resident.sum()) > before and not ref.done:
                flags.append((shaded, r._normals_dirty))
                r._sync_normals()
            time.sleep(0.01)
        assert any(s for s, _ in flags) and any(not s for s, _ in flags)
        assert all((dirty is False) == shaded for shaded, dirty in flags), flags
    finally:
        frame.release()
