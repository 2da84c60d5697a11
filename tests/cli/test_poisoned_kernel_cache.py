"""A numba cache entry that cannot be loaded is compiled again, with one warning, not a failure.

A script that imported tagcast's sources by their folder's name (``app.renderer.skip_cells``)
cached kernels whose environment names module ``app``; every tagcast process then failed on
them ("No module named 'app'"; the viewer: "this frame failed") until the entries were deleted
by hand — twice on the shared machine today (STATUS 09:39, 12:49).  Reproduced here with a tiny package: a
parallel kernel cached as ``pkgx.tiny``, then loaded as ``tiny`` where ``pkgx`` is not
importable."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
from tagcast.cli.main import main

KERNEL = """from numba import njit, prange
import numpy as np


@njit(cache=True, parallel=True)
def scaled(a):
    out = np.empty_like(a)
    for i in prange(a.size):
        out[i] = a[i] + 1.0
    return out
"""

CALL = "import numpy as np, tiny; print(tiny.scaled(np.ones(3)).tolist())"


def _python(code, *, cwd, path, cache):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(path))
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


def _poisoned_cache(tmp_path):
    """(package folder, cache folder, a folder elsewhere): ``tiny``'s kernel cached as module
    ``pkgx.tiny``, so that loading it as ``tiny`` from elsewhere meets an entry naming a module
    that is not importable there."""
    pkg = tmp_path / "pkgx"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "tiny.py").write_text(KERNEL)
    cache, elsewhere = tmp_path / "cache", tmp_path / "elsewhere"
    elsewhere.mkdir()
    first = _python("import numpy as np, pkgx.tiny as t; print(t.scaled(np.ones(3)).tolist())",
                    cwd=tmp_path, path=tmp_path, cache=cache)
    assert first.returncode == 0 and first.stdout.strip() == "[2.0, 2.0, 2.0]", first.stderr
    return pkg, cache, elsewhere


def test_a_kernel_cached_under_another_module_name_is_compiled_again(tmp_path):
    pkg, cache, elsewhere = _poisoned_cache(tmp_path)
    # the failure as it was: the cached entry names module pkgx, which is not importable here
    plain = _python(CALL, cwd=elsewhere, path=pkg, cache=cache)
    assert plain.returncode != 0 and "No module named 'pkgx'" in plain.stderr
    guarded = _python("from tagcast._numba_cache import guard_cache_loads; guard_cache_loads()\n"
                      + CALL, cwd=elsewhere, path=pkg, cache=cache)
    assert guarded.returncode == 0 and guarded.stdout.strip() == "[2.0, 2.0, 2.0]", guarded.stderr
    assert guarded.stderr.strip().splitlines() == [
        "tagcast: warning: numba's cached scaled could not be loaded (No module named 'pkgx'); "
        "compiling it again"]
    # ... and the entry was written again: a process without the guard now loads it
    healed = _python(CALL, cwd=elsewhere, path=pkg, cache=cache)
    assert healed.returncode == 0 and healed.stdout.strip() == "[2.0, 2.0, 2.0]", healed.stderr


def test_every_command_runs_with_the_guard(tmp_path, capsys, monkeypatch):
    import nibabel as nib
    from numba.core import caching

    # tests/conftest.py guards the test process itself: take its mark off, so only main's counts
    monkeypatch.delattr(caching.Cache, "_tagcast_load_guarded", raising=False)
    path = tmp_path / "x.nii.gz"
    nib.save(nib.Nifti1Image(np.zeros((4, 4, 4), np.uint8), np.eye(4)), str(path))
    assert main(["info", str(path)]) == 0
    assert getattr(caching.Cache, "_tagcast_load_guarded", False)


TEST_OF_THE_KERNEL = """import numpy as np
import tiny


def test_the_kernel():
    assert tiny.scaled(np.ones(3)).tolist() == [2.0, 2.0, 2.0]
"""


def test_a_pytest_run_treats_a_poisoned_entry_as_a_miss(tmp_path):
    """tests/conftest.py guards the test process too (tests call tagcast in-process, outside the
    CLI's guard): a pytest run with it passes on the poisoned entry, one without it fails."""
    from tests.conftest import REPO

    pkg, cache, elsewhere = _poisoned_cache(tmp_path)
    (elsewhere / "test_tiny.py").write_text(TEST_OF_THE_KERNEL)

    def pytest_run(*plugins):
        env = dict(os.environ, NUMBA_CACHE_DIR=str(cache),
                   PYTHONPATH=os.pathsep.join([str(pkg), str(REPO)]))
        return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                               *plugins, "test_tiny.py"], cwd=elsewhere, env=env,
                              capture_output=True, text=True, timeout=300)

    bare = pytest_run()
    assert bare.returncode == 1 and "No module named 'pkgx'" in bare.stdout, bare.stdout
    guarded = pytest_run("-p", "tests.conftest")
    assert guarded.returncode == 0 and "1 passed" in guarded.stdout, guarded.stdout + guarded.stderr
