"""The real window queues each pointer motion at its own place (WALK, session 4): the cursor
callback read glfw.get_cursor_pos — where the pointer is when the callback runs — so all the
motions of one poll got the last place, and a square Scissors outline dragged quickly under
Xvfb (xdotool, 20 ms between corners) cut a triangle: a corner was lost."""

import json
import os
import shutil
import subprocess
import sys

import pytest

from tests.conftest import REPO
from tests.viewer.test_window_xvfb import xvfb_display  # noqa: F401 - the fixture

SCRIPT = r"""
import json, subprocess, sys, time
import glfw
from tagcast.viewer.actions import scene
from tagcast.model.state import ViewerState
from tagcast.viewer.window import ViewerWindow
from tests.viewer.test_actions import synthetic_scene

st = ViewerState()
scene.load_scene(st, *synthetic_scene())
w = ViewerWindow(st, (640, 400))
w.scripted = True
for _ in range(3):
    assert w.frame()
corners = [(100, 120), (300, 120), (300, 300), (100, 300)]
w.input.events.clear()
if sys.argv[1] == "xdotool":     # real X motions, all before the next poll
    x0, y0 = glfw.get_window_pos(w.window)
    for x, y in corners:
        subprocess.run(["xdotool", "mousemove", str(x0 + x), str(y0 + y)], check=True)
    time.sleep(0.3)
    glfw.poll_events()
else:                            # the callback as glfw calls it, pointer elsewhere meanwhile
    for x, y in corners:
        w.impl.mouse_callback(w.window, float(x), float(y))
print(json.dumps([list(e[1:]) for e in w.input.events if e[0] == "pos"]))
w.close()
"""

CORNERS = [[100.0, 120.0], [300.0, 120.0], [300.0, 300.0], [100.0, 300.0]]


def _run(display, tmp_path, how):
    env = dict(os.environ, DISPLAY=display, XDG_CONFIG_HOME=str(tmp_path / "cfg"),
               PYTHONPATH=str(REPO))
    env.pop("PYOPENGL_PLATFORM", None)
    res = subprocess.run([sys.executable, "-c", SCRIPT, how], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_each_motion_callback_is_queued_at_its_own_place(xvfb_display, tmp_path):  # noqa: F811
    assert _run(xvfb_display, tmp_path, "callback") == CORNERS


def test_quick_x_motions_keep_every_corner(xvfb_display, tmp_path):  # noqa: F811
    if shutil.which("xdotool") is None:
        pytest.skip("xdotool is not installed (apt-get install xdotool)")
    seen = _run(xvfb_display, tmp_path, "xdotool")
    assert [p for p in seen if p in CORNERS] == CORNERS, seen
