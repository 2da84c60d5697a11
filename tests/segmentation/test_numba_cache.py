"""No writable numba cache (read-only install, no writable HOME, as in a container): the kernels
still import and run (issue 14: ``render`` failed with "cannot cache function `_mark_dense`").

The package is copied to a temporary folder where every ``__pycache__`` is a plain file and HOME
and XDG_CACHE_HOME point below ``/dev/null``, so no user — root included — can create numba's
in-tree or user-wide cache folders; a control run shows that numba itself then fails.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def unwritable_install(tmp_path_factory):
    root = tmp_path_factory.mktemp("ro_install")
    site = root / "site"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc")
    shutil.copytree(REPO / "app", site / "tagcast", ignore=ignore)
    for src, dst in (("segmentation", "segmentation"), ("shaders", "shaders"), ("assets", "assets")):
        shutil.copytree(REPO / src, site / "tagcast" / dst, ignore=ignore)
    (site / "probe").mkdir()
    (site / "probe" / "__init__.py").write_text("")
    (site / "probe" / "kernel.py").write_text("from numba import njit\n\n"
                                                "@njit(cache=True)\ndef twice(x):\n    return 2 * x\n")
    for folder in [site, *[p for p in site.rglob("*") if p.is_dir()]]:
        (folder / "__pycache__").write_text("not a folder: numba cannot cache here\n")
    tmp = root / "tmp"
    tmp.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "PYTHON"))}
    env.update(PYTHONPATH=str(site), HOME="/dev/null/home", XDG_CACHE_HOME="/dev/null/cache",
               TMPDIR=str(tmp), PYTHONDONTWRITEBYTECODE="1")
    return site, tmp, env


def _run(code: str, env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=env, cwd="/",
                          capture_output=True, text=True, timeout=300)


def test_control_numba_alone_cannot_cache_there(unwritable_install):
    site, tmp, env = unwritable_install
    res = _run("import probe.kernel", env)
    assert res.returncode != 0 and "cannot cache function" in res.stderr


KERNELS = """
    import numpy as np
    import numba
    from tagcast.renderer import bricks
    from tagcast import _numba_cache
    from tagcast.segmentation import _kernels
    ranges = bricks.intensity_ranges(np.arange(8 ** 3, dtype=np.float32).reshape(8, 8, 8), 0.0, 511.0, 4)
    assert ranges.shape[:3] == (2, 2, 2), ranges.shape
    print(_numba_cache.decision, numba.config.CACHE_DIR, float(ranges[1, 1, 1, 1]))
"""


def test_kernels_import_and_cache_in_a_private_temp_folder(unwritable_install):
    site, tmp, env = unwritable_install
    res = _run(KERNELS, env)
    assert res.returncode == 0, res.stderr[-2000:]
    decision, folder, top = res.stdout.split()
    assert decision == "temporary" and Path(folder).parent == tmp
    assert float(top) == pytest.approx(1.0)
    assert any(Path(folder).rglob("*.nbi")), "the compiled kernel was cached there"


def test_kernels_run_uncached_when_no_folder_at_all_is_writable(unwritable_install):
    site, tmp, env = unwritable_install
    # the decision is taken when tagcast is imported: make the temp folder unusable first
    code = ("import tempfile\ntempfile.tempdir = '/dev/null/tmp'\n" + textwrap.dedent(KERNELS))
    res = _run(code, env)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.split()[0] == "uncached"


def test_a_kernel_cached_under_the_old_module_layout_is_not_loaded(tmp_path):
    # the backend was the top-level `segmentation` before it became `tagcast.segmentation`; numba's
    # in-tree cache would load such kernels again (same file, same time stamp) and fail with "No
    # module named 'segmentation'": tagcast's kernels go to a folder of their own per release
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")
    # ... and per numba version: an index another numba wrote is discarded and rewritten, so two
    # environments of one checkout took turns recompiling everything
    res = _run("import tagcast, numba; from tagcast import _numba_cache; "
               "print(_numba_cache.decision, numba.config.CACHE_DIR, tagcast.__version__, "
               "numba.__version__)", env)
    assert res.returncode == 0, res.stderr[-2000:]
    decision, folder, version, numba_version = res.stdout.split()
    assert decision == "user" and Path(folder) == \
        tmp_path / "cache" / "tagcast" / f"numba{numba_version}-tagcast{version}"
    user_set = dict(env, NUMBA_CACHE_DIR=str(tmp_path / "mine"))
    res = _run("import tagcast, numba; print(numba.config.CACHE_DIR)", user_set)
    assert res.stdout.strip() == str(tmp_path / "mine")      # the user's own choice wins
