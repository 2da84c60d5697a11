"""`tagcast view` on the command line: no display, bad arguments, bad files — one-line errors."""

import os
import subprocess
import sys

from tests.conftest import REPO

NO_DISPLAY = ("tagcast: error: no display available for the viewer; use 'tagcast render … -o "
              "out.png' for headless pictures")


def _tagcast(*args, env_extra=None, drop=("DISPLAY", "WAYLAND_DISPLAY")):
    env = {k: v for k, v in os.environ.items() if k not in drop}
    env.update(env_extra or {})
    return subprocess.run([sys.executable, "-m", "app", *args], cwd=REPO, capture_output=True,
                          text=True, timeout=120, env=env)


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
