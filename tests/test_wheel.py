"""The wheel is self-contained: built from the repo, installed into a fresh venv, it runs the demo.

Builds with ``python -m build --wheel`` when the ``build`` package is there, else
``pip wheel --no-deps``, from a copy of the packaging inputs (so no build/ or egg-info lands in
the checkout).  The new venv sees the running interpreter's site-packages through a ``.pth`` line (so the
runtime dependencies need not be downloaded again; plain path lines do not run the editable
install's finder); the wheel goes in with ``--no-deps --force-reinstall``.  Then, from an empty
folder outside the checkout, ``<venv>/bin/tagcast info --demo --json`` must work, importing
tagcast from the venv's site-packages (not from the checkout or an editable install), and the
wheel must hold one top-level package, ``tagcast/``.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
import pytest
from tests.waiting import HANG_S

pytestmark = pytest.mark.slow  # CI's lower-bound step runs the fast tests only

REPO = Path(__file__).resolve().parents[1]
PACKAGE_INPUTS = ("pyproject.toml", "README.md", "LICENSE", "app", "segmentation", "shaders", "assets")


def _clean_env() -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "TAGCAST_DEBUG")}
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    return env


def _run(cmd, cwd, timeout=HANG_S):
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, env=_clean_env(), capture_output=True,
                          text=True, timeout=timeout)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))} failed ({proc.returncode}):\n" \
                                 f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


def _build_wheel(tmp: Path) -> Path:
    src = tmp / "src"
    src.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info", "build", "dist")
    for name in PACKAGE_INPUTS:
        p = REPO / name
        if p.is_dir():
            shutil.copytree(p, src / name, ignore=ignore)
        elif p.exists():
            shutil.copy2(p, src / name)
    dist = tmp / "dist"
    if importlib.util.find_spec("build") is not None:
        _run([sys.executable, "-m", "build", "--wheel", "--outdir", dist, src], cwd=tmp)
    else:
        _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", dist, src], cwd=tmp)
    wheels = sorted(dist.glob("tagcast-*.whl"))
    assert len(wheels) == 1, wheels
    return wheels[0]


def test_wheel_installs_into_a_fresh_venv_and_runs_the_demo(tmp_path):
    wheel = _build_wheel(tmp_path)

    names = zipfile.ZipFile(wheel).namelist()
    top_level = {n.split("/")[0] for n in names if not n.split("/")[0].endswith((".dist-info", ".data"))}
    assert top_level == {"tagcast"}, top_level
    assert any(n.startswith("tagcast/shaders/") and n.endswith(".glsl") for n in names), names
    assert "tagcast/assets/demo.py" in names
    assert any(n.startswith("tagcast/assets/") and n.endswith(".json") for n in names)
    assert "tagcast/segmentation/pipeline.py" in names and "tagcast/cli/main.py" in names
    for repo_file in (REPO / "shaders").glob("*.glsl"):  # every shader file ships
        assert f"tagcast/shaders/{repo_file.name}" in names
    assert not any(n.endswith((".nii", ".nii.gz")) for n in names)

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], cwd=tmp_path)
    py = venv / "bin" / "python"
    site = Path(_run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                     cwd=tmp_path).stdout.strip())
    parent_sites = [p for p in sys.path if p.endswith("site-packages")]
    (site / "_tagcast_test_deps.pth").write_text("\n".join(parent_sites) + "\n")
    _run([sys.executable, "-m", "pip", "--python", py, "install", "--no-deps", "--force-reinstall",
          "--no-index", "-q", wheel], cwd=tmp_path)

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    where = _run([py, "-c", "import tagcast, tagcast.shaders, sysconfig; print(tagcast.__file__); "
                  "print(tagcast.shaders.__file__); print(sysconfig.get_paths()['purelib'])"],
                 cwd=elsewhere).stdout.split()
    site = Path(where[2]).resolve()
    assert site.is_relative_to(venv.resolve()), where
    for module_file in where[:2]:
        assert Path(module_file).resolve().is_relative_to(site), where
        assert not Path(module_file).resolve().is_relative_to(REPO), where
    installed = {p.name for p in site.iterdir() if not p.name.endswith((".dist-info", ".pth"))}
    assert installed == {"tagcast"}, installed   # no top-level app, segmentation, shaders, assets
    version = _run([venv / "bin" / "tagcast", "--version"], cwd=elsewhere).stdout.split()[-1]
    assert version == _run([py, "-c", "import tagcast; print(tagcast.__version__)"],
                           cwd=elsewhere).stdout.strip()

    script = venv / "bin" / "tagcast"
    assert script.read_text().splitlines()[0].startswith("#!") and str(venv) in script.read_text().splitlines()[0]
    proc = _run([script, "info", "--demo", "--json"], cwd=elsewhere, timeout=HANG_S)
    report = json.loads(proc.stdout)
    assert report["kind"] == "demo" and len(report["shape"]) == 3
    assert report["labels"] and report["units"] == "HU"
