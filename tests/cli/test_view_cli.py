"""`tagcast view` on the command line: no display, bad arguments, bad files — one-line errors."""

import os
import subprocess
import sys

from tests.conftest import REPO
from tests.waiting import HANG_S

NO_DISPLAY = ("tagcast: error: no display available for the viewer; 'tagcast view … --frames N "
              "--screenshot OUT.png' draws it headless, 'tagcast render --demo -o demo.png' draws "
              "the 3D view")


def _tagcast(*args, env_extra=None, drop=("DISPLAY", "WAYLAND_DISPLAY")):
    env = {k: v for k, v in os.environ.items() if k not in drop}
    env.update(env_extra or {})
    return subprocess.run([sys.executable, "-m", "tagcast", *args], cwd=REPO, capture_output=True,
                          text=True, timeout=HANG_S, env=env)


def test_without_a_display_view_says_so_in_one_line():
    res = _tagcast("view", "--demo")
    assert res.returncode == 2
    assert res.stderr.strip() == NO_DISPLAY


def test_plain_tagcast_is_the_demo_viewer_and_says_the_same_without_display():
    res = _tagcast()
    assert res.returncode == 2 and res.stderr.strip() == NO_DISPLAY


def test_a_display_that_cannot_be_opened_gives_the_same_line():
    res = _tagcast("view", "--demo", env_extra={"DISPLAY": ":987"})
    assert res.returncode == 2
    assert res.stderr.strip() == NO_DISPLAY


def test_screenshot_needs_frames():
    res = _tagcast("view", "--demo", "--screenshot", "x.png")
    assert res.returncode == 2 and "need --frames" in res.stderr
    assert "Traceback" not in res.stderr


def test_file_and_demo_together_are_refused():
    res = _tagcast("view", "a.nii", "--demo")
    assert res.returncode == 2 and "either FILE or --demo" in res.stderr


def test_bad_size_is_a_one_line_error():
    res = _tagcast("view", "--demo", "--size", "big")
    assert res.returncode == 2 and "--size" in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_missing_file_is_a_one_line_error_with_a_display(tmp_path):
    res = _tagcast("view", str(tmp_path / "nope.nii.gz"), env_extra={"DISPLAY": ":987"})
    assert res.returncode == 2
    line = res.stderr.strip()
    assert line.startswith("tagcast: error:") and "\n" not in line and "nope.nii.gz" in line


def test_screenshot_into_a_missing_folder_is_refused_before_anything_runs(tmp_path):
    res = _tagcast("view", "--demo", "--frames", "1", "--screenshot", str(tmp_path / "no" / "x.png"))
    assert res.returncode == 2 and "does not exist" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_without_a_display_frames_and_screenshot_draw_the_whole_ui_headless(tmp_path):
    import json

    import numpy as np
    from PIL import Image

    shot, stats = tmp_path / "ui.png", tmp_path / "stats.json"
    res = _tagcast("view", "--demo", "--demo-size", "32", "--size", "900x600", "--frames", "3",
                   "--screenshot", str(shot), "--stats", str(stats))
    assert res.returncode == 0, res.stderr
    img = np.asarray(Image.open(shot))
    assert img.shape[:2] == (600, 900)
    summary = json.loads(stats.read_text())
    assert summary["frames"] == 3 and summary["host"] == "HeadlessUI"
    # the panel on the right: white text on ImGui's dark widgets (its default button blue);
    # the 3D view on the left: the shaded organs, thousands of colours
    panel, view = img[20:580, 450:890, :3].astype(int), img[20:380, 0:430, :3].astype(int)
    white = (panel == 255).all(-1).sum()
    button_blue = ((panel[..., 2] - panel[..., 0]) > 60).sum()
    assert white > 2000 and button_blue > 2000, (white, button_blue)
    assert len(np.unique(view.reshape(-1, 3), axis=0)) > 1000
