"""The one real-window test: `tagcast view --demo --frames 5 --screenshot out.png` under Xvfb."""

import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

from tests.conftest import REPO


@pytest.fixture(scope="module")
def xvfb_display():
    """Start `Xvfb :N` for this module (skips, saying why, when Xvfb is not installed)."""
    exe = shutil.which("Xvfb")
    if exe is None:
        pytest.skip("Xvfb is not installed (apt-get install xvfb); CI installs it")
    for n in range(91, 120):
        if os.path.exists(f"/tmp/.X11-unix/X{n}") or os.path.exists(f"/tmp/.X{n}-lock"):
            continue
        proc = subprocess.Popen([exe, f":{n}", "-screen", "0", "1280x900x24", "-nolisten", "tcp"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for _ in range(50):
            if os.path.exists(f"/tmp/.X11-unix/X{n}"):
                break
            if proc.poll() is not None:
                break
            time.sleep(0.1)
        if proc.poll() is None:
            yield f":{n}"
            proc.terminate()
            proc.wait(timeout=10)
            return
    pytest.skip("could not start Xvfb on any display :91…:119")


def test_view_demo_runs_frames_and_saves_a_screenshot_of_the_volume(xvfb_display, tmp_path):
    out, stats = tmp_path / "out.png", tmp_path / "stats.json"
    env = dict(os.environ, DISPLAY=xvfb_display, XDG_CONFIG_HOME=str(tmp_path / "cfg"))
    env.pop("WAYLAND_DISPLAY", None)
    env.pop("PYOPENGL_PLATFORM", None)
    res = subprocess.run([sys.executable, "-m", "tagcast", "view", "--demo", "--demo-size", "64",
                          "--frames", "5", "--size", "960x640", "--screenshot", str(out),
                          "--stats", str(stats)], cwd=tmp_path, env={**env, "PYTHONPATH": str(REPO)},
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    from PIL import Image

    img = np.asarray(Image.open(out))
    assert img.shape == (640, 960, 3)
    view = img[:400, :450]                  # the 3D view (left, above the slice strip)
    colourful = np.ptp(view.astype(int), axis=-1) > 40
    assert colourful.mean() > 0.05           # the tagged organs are there, in colour
    panel = img[:, -400:]
    assert len(np.unique(panel.reshape(-1, 3), axis=0)) > 20
    s = json.loads(stats.read_text())
    assert s["frames"] == 5 and len(s["cpu_ms"]) == 5 and len(s["wall_ms"]) == 5
    assert s["framebuffer_size"] == [960, 640]
    assert not list(tmp_path.glob("*.ini"))  # the imgui.ini file is disabled


RESIZE_SCRIPT = r"""
import json, sys
import glfw
from tagcast.viewer.actions import scene
from tagcast.model.state import ViewerState
from tagcast.viewer.window import ViewerWindow
from tests.viewer.test_actions import synthetic_scene

st = ViewerState()
scene.load_scene(st, *synthetic_scene())
w = ViewerWindow(st, (640, 400))
w.scripted = True     # poll events without waiting (ViewerHost.scripted)
seen = []
def frames(n):
    for _ in range(n):
        assert w.frame()
    seen.append([list(w.sizes()[1]), list(w.frame_ui.view3d_pixels().shape[:2])])
frames(3)
glfw.set_window_size(w.window, 900, 520)
frames(4)
glfw.iconify_window(w.window)
frames(3)
glfw.restore_window(w.window)
glfw.set_window_size(w.window, 500, 300)
frames(4)
glfw.set_window_should_close(w.window, True)   # the user closes the window
assert w.frame() is False
w.close()
w.close()                                        # closing twice is harmless
print(json.dumps(seen))
"""


def test_resizing_and_minimising_the_window_never_crash(xvfb_display, tmp_path):
    env = dict(os.environ, DISPLAY=xvfb_display, XDG_CONFIG_HOME=str(tmp_path / "cfg"),
               PYTHONPATH=str(REPO))
    env.pop("PYOPENGL_PLATFORM", None)
    res = subprocess.run([sys.executable, "-c", RESIZE_SCRIPT], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    seen = json.loads(res.stdout.strip().splitlines()[-1])
    assert seen[0][0] == [640, 400]
    assert seen[1][0] == [900, 520]
    fb, view = seen[1]
    assert view[1] == 900 - 460 and view[0] == round(520 - 520 / 3)   # the 3D view followed
    assert seen[-1][0] == [500, 300]
