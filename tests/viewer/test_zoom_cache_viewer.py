"""``tagcast view --brick-cache`` on a multiscale OME-Zarr over the budget: the viewer frame pumps
the zoom-following brick cache (scene_open → ZoomRefinement → Refiner), the indicator says what is
resident and pending, zooming into a corner brings that corner's level-0 bricks within the budget,
and a label edit stops it cleanly."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.model.state import ViewerState  # noqa: E402
from tagcast.renderer.zoom_cache import ZoomRefinement  # noqa: E402
from tagcast.scene_open import open_scene  # noqa: E402
from tagcast.viewer.actions import scene as scene_actions  # noqa: E402
from tagcast.viewer.frame import ViewerFrame  # noqa: E402

from tests.viewer.test_refine_viewer import SHAPE, SIZE, _write  # noqa: E402

BUDGET_MB = 2.0     # level 0 (96×80×64, ~2.9 MB of textures) does not fit


@pytest.fixture(scope="module")
def zarr_image(tmp_path_factory):
    return _write(tmp_path_factory.mktemp("zoomcache") / "img.ome.zarr", chunks=16)


def _frame(gl_ctx, opened):
    st = ViewerState()
    scene_actions.show_opened(st, opened)
    frame = ViewerFrame(gl_ctx, st)
    frame.refiner.take_opened(st)
    return frame, st


def _pump(frame, limit=80):
    """Frames until the cache has nothing left to do; returns how many."""
    for n in range(limit):
        frame.render_3d(SIZE)
        if frame.refinement.cache is not None:
            frame.refinement.cache.wait_inflight()   # the reader thread's bricks, by count not time
        if not frame.refinement.active:
            frame.render_3d(SIZE)
            return n + 1
    raise AssertionError("the brick cache is still busy")


def test_zooming_in_the_viewer_brings_the_corner_to_level_0_within_the_budget(gl_ctx, zarr_image):
    opened = open_scene(zarr_image, budget_mb=BUDGET_MB, quick_voxels=20_000, brick_cache=True)
    ref = opened.refinement
    assert isinstance(ref, ZoomRefinement)
    ref.options.update(brick=16, loads_per_frame=4)
    frame, st = _frame(gl_ctx, opened)
    try:
        _pump(frame)
        cache = ref.cache
        budget = int(BUDGET_MB * 2**20)
        assert cache.gpu_bytes() <= budget and not cache.over_budget
        text = frame.refiner.indicator(st)
        assert text.startswith("bricks: ") and "0 pending" in text
        st.camera.target = (np.asarray(st.volume.affine) @ [2.0, 2.0, 2.0, 1.0])[:3]   # a corner
        st.camera.zoom = 4.0
        st.camera.azimuth, st.camera.elevation = 200.0, -25.0
        assert frame.refinement.active                       # the view changed: new requests
        rev0, loaded0 = ref.revision, cache.loaded
        frames = _pump(frame)
        assert frames >= 2
        # the picture is redrawn when the new bricks are worth it, not after every batch of 4
        batches = -(-(cache.loaded - loaded0) // 4)
        redraws = ref.revision - rev0
        assert batches >= 3 and 1 <= redraws < batches
        lv = cache.virtual.page.level_map()
        assert lv[0, 0, 0] == 0                              # the corner zoomed onto
        assert (lv > 0).any()           # the budget does not hold all of level 0: the rest is coarser
        assert cache.gpu_bytes() <= budget
        assert "finest level 0" in frame.refiner.indicator(st)
        assert frame.renderer.virtual is cache.virtual
        assert cache._pool is not None                      # the viewer reads off the GL thread
    finally:
        frame.release()


def test_a_label_edit_stops_the_brick_cache_and_draws_the_state(gl_ctx, zarr_image):
    opened = open_scene(zarr_image, budget_mb=BUDGET_MB, quick_voxels=20_000, brick_cache=True)
    opened.refinement.options.update(brick=16)
    frame, st = _frame(gl_ctx, opened)
    try:
        frame.render_3d(SIZE)                                # uploads the coarse level
        frame.render_3d(SIZE)                                # builds the cache
        assert frame.renderer.virtual is not None
        st.labels.ids[:4, :4, :4] = 1
        st.labels_changed((slice(0, 4), slice(0, 4), slice(0, 4)))
        frame.render_3d(SIZE)
        assert frame.renderer.virtual is None and not frame.refinement.active
        assert frame.refiner.indicator(st) == ""
        assert st.volume.data.shape != SHAPE                 # the coarse level stays the state's
    finally:
        frame.release()


def test_view_draws_through_the_brick_cache_by_default_and_not_with_the_flag_off(zarr_image, tmp_path):
    import json
    import os
    import subprocess
    import sys

    from tests.conftest import REPO
    from tests.waiting import HANG_S

    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}

    def view(*extra, name="s.json"):
        stats = tmp_path / name
        stats.unlink(missing_ok=True)
        res = subprocess.run([sys.executable, "-m", "tagcast", "view", str(zarr_image), *extra,
                              "--frames", "4", "--size", "640x400", "--stats", str(stats)],
                             cwd=REPO, capture_output=True, text=True, timeout=HANG_S, env=env)
        return res, (json.loads(stats.read_text()) if stats.exists() else None)

    for extra in ((), ("--brick-cache",)):          # the default, and the flag kept for scripts
        res, d = view("--gpu-budget", f"{BUDGET_MB}", *extra)
        assert res.returncode == 0, res.stderr
        assert d["refinement"].startswith("bricks: ") and "resident" in d["refinement"]
    res, d = view("--gpu-budget", f"{BUDGET_MB}", "--no-brick-cache")
    assert res.returncode == 0, res.stderr
    assert d["refinement"].startswith("level "), d["refinement"]   # the one-level refinement
    # too small a budget for one brick next to the coarse textures: said in one line, no traceback
    res, _ = view("--gpu-budget", "0.06", name="t.json")
    assert "Traceback" not in res.stderr


def test_the_file_tab_opens_through_the_brick_cache_as_the_command_line_did(zarr_image):
    from tagcast.viewer.loading import LoadJob

    st = ViewerState()
    st.gpu_budget_mb = BUDGET_MB
    for brick_cache, kind in ((True, ZoomRefinement), (False, None)):
        st.brick_cache = brick_cache      # `tagcast view` sets it from --brick-cache / --no-brick-cache
        for job_kind in ("volume", "path"):
            job = LoadJob(kind=job_kind, path=str(zarr_image), budget_mb=st.gpu_budget_mb,
                          brick_cache=st.brick_cache)
            out = job._work()
            opened = out[1] if job_kind == "path" else out
            if kind is None:            # one level: the finest that fits, or its refinement
                assert not isinstance(opened.refinement, ZoomRefinement)
            else:
                assert isinstance(opened.refinement, kind)


@pytest.fixture(scope="module")
def ctsm_zarr(tmp_path_factory, totalseg_dir):
    """USERTEST's case: the shared small CT and its 41 labels, converted with 32³ chunks (2 levels;
    level 0 needs ~1.8 MB of textures, level 1 ~0.2 MB)."""
    import subprocess
    import sys

    from tests.conftest import REPO
    from tests.waiting import HANG_S

    out = tmp_path_factory.mktemp("ctsm") / "ctsm.ome.zarr"
    subprocess.run([sys.executable, "-m", "tagcast", "convert", str(totalseg_dir / "example_ct_sm.nii.gz"),
                    "--labels", str(totalseg_dir / "example_seg.nii.gz"), "-o", str(out), "--chunks", "32"],
                   cwd=REPO, check=True, capture_output=True, timeout=HANG_S)
    return out


def _picture(frame, size=(160, 120)):
    for _ in range(6):
        frame.render_3d(size)
        if frame.refinement is not None and frame.refinement.cache is not None:
            frame.refinement.cache.wait_inflight()
        if not frame.refiner.active:
            break
    frame.render_3d(size, force=True)
    return frame.view3d_pixels().copy()


def test_a_budget_too_small_for_the_brick_cache_draws_the_coarse_level_and_says_what_would_fit(
        gl_ctx, ctsm_zarr):
    import re

    opened = open_scene(ctsm_zarr, budget_mb=1.0, brick_cache=True)
    assert isinstance(opened.refinement, ZoomRefinement)
    frame, st = _frame(gl_ctx, opened)
    try:
        got = _picture(frame)
        assert not st.error, st.error                        # no 'refinement stopped' popup
        assert frame.renderer.virtual is None                # the renderer's own level-1 textures
        text = frame.refiner.indicator(st)
        m = re.search(r"budget full: showing level 1 here; --gpu-budget ([0-9.]+) would show level 0", text)
        assert m, text
        need = float(m.group(1))
        assert st.status == m.group(0)                      # the status line says it too
    finally:
        frame.release()
    # the picture is level 1's, as the one-level path draws it at the same budget
    plain = open_scene(ctsm_zarr, budget_mb=1.0, brick_cache=False)
    frame, st = _frame(gl_ctx, plain)
    try:
        want = _picture(frame)
        assert st.volume.data.shape[:3] == (61, 51, 15)
    finally:
        frame.release()
    assert (got > 0).any() and np.array_equal(got, want)
    # the budget the hint names does show level 0, and 0.1 MB less does not
    assert open_scene(ctsm_zarr, budget_mb=need).volume.data.shape[:3] == (122, 101, 30)
    assert open_scene(ctsm_zarr, budget_mb=need - 0.1, brick_cache=True).volume.data.shape[:3] != (122, 101, 30)


def _brick_frame(gl_ctx, zarr_image, budget_mb):
    opened = open_scene(zarr_image, budget_mb=budget_mb, quick_voxels=20_000, brick_cache=True)
    if isinstance(opened.refinement, ZoomRefinement):
        opened.refinement.options.update(brick=16, loads_per_frame=64)
    frame, st = _frame(gl_ctx, opened)
    if isinstance(opened.refinement, ZoomRefinement):
        _pump(frame)
    else:                           # level 0 fits whole: the one-level refinement reads it
        for _ in range(400):
            frame.render_3d(SIZE)
            if not frame.refiner.active:
                break
    return frame, st, opened.refinement


def test_a_view_wanting_more_bricks_than_the_budget_holds_keeps_drawing_and_says_so(gl_ctx, zarr_image):
    import re

    # 1 MB: the cache holds the coarsest level and ~20 finer bricks; the framed view wants more
    frame, st, ref = _brick_frame(gl_ctx, zarr_image, 1.0)
    try:
        assert not st.error, st.error
        cache = ref.cache
        text = frame.refiner.indicator(st)
        m = re.search(r"budget full: showing level (\S+) here; --gpu-budget ([0-9.]+) would show level 0", text)
        assert m, text
        assert cache.gpu_bytes() <= 2**20
        lv = cache.virtual.page.level_map()
        assert (lv < cache.grid.n_levels).all()             # every brick still drawn from some level
        assert (lv > 0).any()                               # not all at level 0
        need = float(m.group(2))
        assert st.status == m.group(0)
    finally:
        frame.release()
    # the budget the hint names holds every brick the same view wants
    frame, st, ref = _brick_frame(gl_ctx, zarr_image, need)
    try:
        assert not st.error, st.error
        if isinstance(ref, ZoomRefinement):
            text = frame.refiner.indicator(st)
            assert "budget full" not in text and "0 pending, finest level 0" in text, text
        else:                       # the hint's budget draws level 0 whole (less than its bricks)
            assert st.volume.data.shape == SHAPE
        # and 0.1 MB less does not show all of it
        opened = open_scene(zarr_image, budget_mb=need - 0.1, quick_voxels=20_000, brick_cache=True)
        assert isinstance(opened.refinement, ZoomRefinement)
    finally:
        frame.release()


def test_view_at_a_small_budget_reports_the_level_in_its_stats_and_refuses_an_impossible_one(
        ctsm_zarr, tmp_path):
    import json
    import os
    import subprocess
    import sys

    from tests.conftest import REPO
    from tests.waiting import HANG_S, without_progress

    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}

    def view(budget, *extra):
        stats = tmp_path / "s.json"
        stats.unlink(missing_ok=True)
        res = subprocess.run([sys.executable, "-m", "tagcast", "view", str(ctsm_zarr), "--gpu-budget", budget,
                              "--lut", "totalseg", "--frames", "4", "--size", "640x400", "--stats", str(stats),
                              *extra], cwd=REPO, capture_output=True, text=True, timeout=HANG_S, env=env)
        return res, (json.loads(stats.read_text()) if stats.exists() else None)

    res, d = view("1")
    assert res.returncode == 0 and without_progress(res.stderr) == "", res.stderr
    assert d["refinement"].startswith("level 1 of 0-1 (budget full: showing level 1 here; --gpu-budget ")
    # the coarsest level itself over the budget: one line before opening, as the one-level path says
    lines = []
    for extra in ((), ("--no-brick-cache",)):
        res, d = view("0.1", *extra)
        assert res.returncode == 2 and d is None
        assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr
        lines.append(res.stderr)
    assert lines[0] == lines[1] and lines[0].startswith("tagcast: error: even the coarsest level")
