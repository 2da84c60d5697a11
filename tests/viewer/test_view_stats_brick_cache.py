"""`tagcast view X.ome.zarr --frames N --stats S.json`: the brick cache's state as numbers in the
stats (``brick_cache``: resident bricks in all and per level, pending bricks, the finest level
drawn and wanted, GPU bytes used against the budget, the budget-full hint) — before, only the
indicator's text (``refinement``) said it.  The numbers agree with the indicator the run drew."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tests.conftest import REPO  # noqa: E402
from tests.viewer.test_refine_viewer import _write  # noqa: E402
from tests.viewer.test_zoom_cache_viewer import ctsm_zarr  # noqa: E402, F401
from tests.waiting import HANG_S, without_progress  # noqa: E402

KEYS = {"fallback", "resident_bricks", "resident_by_level", "pending_bricks", "finest_level_drawn",
        "finest_level_wanted", "budget_bytes_used", "budget_bytes", "over_budget", "budget_note"}


@pytest.fixture(scope="module")
def zarr_image(tmp_path_factory):
    return _write(tmp_path_factory.mktemp("statsbricks") / "img.ome.zarr", chunks=16)


def _view(path, tmp_path, *extra):
    stats = tmp_path / "s.json"
    stats.unlink(missing_ok=True)
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    res = subprocess.run([sys.executable, "-m", "tagcast", "view", str(path), "--frames", "12",
                          "--size", "640x400", "--stats", str(stats), *extra],
                         cwd=REPO, capture_output=True, text=True, timeout=HANG_S, env=env)
    assert res.returncode == 0 and without_progress(res.stderr) == "", res.stderr
    return json.loads(stats.read_text())


def test_stats_carry_the_brick_caches_numbers(zarr_image, tmp_path):
    d = _view(zarr_image, tmp_path, "--gpu-budget", "2")
    bc = d["brick_cache"]
    assert set(bc) == KEYS and bc["fallback"] is False
    m = re.match(r"bricks: (\d+) resident, (\d+) pending, finest level (\S+)", d["refinement"])
    assert m, d["refinement"]
    assert bc["resident_bricks"] == int(m.group(1)) > 0
    assert bc["pending_bricks"] == int(m.group(2))
    assert str(bc["finest_level_wanted"]) == m.group(3)
    assert sum(bc["resident_by_level"].values()) == bc["resident_bricks"]
    levels = sorted(int(L) for L in bc["resident_by_level"])
    assert bc["finest_level_drawn"] in levels and levels[-1] == 2    # the pinned coarsest of 3
    assert bc["budget_bytes"] == 2 * 2**20
    assert 0 < bc["budget_bytes_used"] <= bc["budget_bytes"] and bc["over_budget"] is False


def test_a_budget_too_small_for_the_cache_says_fallback(ctsm_zarr, tmp_path):  # noqa: F811
    d = _view(ctsm_zarr, tmp_path, "--gpu-budget", "1", "--lut", "totalseg")
    bc = d["brick_cache"]
    assert set(bc) == KEYS and bc["fallback"] is True
    assert bc["resident_bricks"] == 0 and bc["finest_level_drawn"] == 1
    assert bc["budget_note"].startswith("budget full: showing level 1 here; --gpu-budget ")
    assert bc["budget_bytes"] == 2**20 and 0 < bc["budget_bytes_used"] <= 2**20


def test_without_a_brick_cache_the_field_is_null(zarr_image, tmp_path):
    d = _view(zarr_image, tmp_path, "--gpu-budget", "2", "--no-brick-cache")
    assert d["brick_cache"] is None and "brick_cache" in d
