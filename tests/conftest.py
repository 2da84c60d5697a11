"""Shared fixtures: one headless EGL context for all GL tests, and the shared real-data folder."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
TOTALSEG = REPO.parent / "shared" / "data" / "totalseg"


def _guard_the_kernel_cache() -> None:
    """Tests call tagcast in-process, outside the CLI's run guard: make a numba cache entry that
    cannot be loaded (one cached under another module name: "No module named 'app'") a cache
    miss here too — compiled again, one warning — instead of failing every test that reaches
    the kernel.  The cache folder stays the one every run shares: a per-run folder would compile
    every kernel on every run (minutes)."""
    from tagcast._numba_cache import guard_cache_loads

    guard_cache_loads()


_guard_the_kernel_cache()   # before any test module imports (and so loads) a kernel


@pytest.fixture(scope="session")
def gl_ctx():
    """A standalone moderngl context on EGL (Mesa llvmpipe here); skips, saying why, if none."""
    try:
        import moderngl

        ctx = moderngl.create_standalone_context(backend="egl")
    except Exception as err:  # noqa: BLE001 - any failure means "no headless GL here"
        pytest.skip(f"no headless EGL OpenGL context could be created: {err}")
    yield ctx
    ctx.release()


@pytest.fixture(scope="session")
def totalseg_dir() -> Path:
    """../shared/data/totalseg, or skip when this checkout has no shared data beside it."""
    if not (TOTALSEG / "example_ct_sm.nii.gz").exists():
        pytest.skip(f"real-data tests need {TOTALSEG} (the shared TotalSegmentator examples), absent here")
    return TOTALSEG


@pytest.fixture(scope="session", autouse=True)
def _private_pyramid_cache(tmp_path_factory):
    """Tests (and the CLI runs they start) never write into the user's pyramid cache."""
    import os

    folder = tmp_path_factory.mktemp("pyramid_cache")
    old = os.environ.get("TAGCAST_PYRAMID_CACHE")
    os.environ["TAGCAST_PYRAMID_CACHE"] = str(folder)
    yield folder
    if old is None:
        os.environ.pop("TAGCAST_PYRAMID_CACHE", None)
    else:
        os.environ["TAGCAST_PYRAMID_CACHE"] = old


@pytest.fixture(autouse=True)
def _private_autosave(tmp_path, monkeypatch):
    """Each test has its own viewer autosave folder, edit journal and config folder (never the
    user's, never another test's)."""
    monkeypatch.setenv("TAGCAST_AUTOSAVE_DIR", str(tmp_path / "autosave"))
    monkeypatch.setenv("TAGCAST_EDIT_JOURNAL_DIR", str(tmp_path / "edit-journal"))   # and journal
    # and config folder: a file a test opens must not land in the user's recent-files list
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
