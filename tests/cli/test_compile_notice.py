"""`tagcast segment` says when numba is about to compile its kernels (a first run after
installing took 33 s instead of 2.3 s in memory, 108 s instead of 10 s with --engine dask,
with nothing on the terminal),
and says nothing once they are cached.  The check reads numba's cache index files."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from tagcast import _numba_cache
from tagcast.cli import compile_notice
from tagcast.cli.main import main
from tagcast.errors import TagcastError

from tests.cli.test_segment_cli import _nifti, _volume

LINE = "segment: compiling the segmentation's numba kernels first"
WORKERS_LINE = "segment: the workers compile the segmentation's numba kernels first"

TINY = "from numba import njit\n\n\n@njit(cache=True)\ndef add(a, b):\n    return a + b\n"


def _uncached_in_a_process(cache, module_dir, call: bool):
    """``uncached`` in a fresh process with ``NUMBA_CACHE_DIR=cache`` (after calling the tiny
    kernel once when ``call``)."""
    code = ("import sys; import tagcast; from tagcast import _numba_cache\n"
            + ("import tiny_kernel; tiny_kernel.add(1, 2)\n" if call else "")
            + "print(_numba_cache.uncached([('tiny_kernel', 'add'), "
              "('tagcast.segmentation._kernels', 'som_train')]))")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(module_dir))
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def test_uncached_follows_numbas_cache(tmp_path):
    (tmp_path / "mod").mkdir()
    (tmp_path / "mod" / "tiny_kernel.py").write_text(TINY)
    cache = tmp_path / "cache"
    cache.mkdir()
    assert _uncached_in_a_process(cache, tmp_path / "mod", call=False) == \
        "['tiny_kernel.add', '_kernels.som_train']"              # an empty cache: both compile
    assert _uncached_in_a_process(cache, tmp_path / "mod", call=True) == "['_kernels.som_train']"
    # a new process finds the compiled kernel; the source changed: it compiles again
    assert _uncached_in_a_process(cache, tmp_path / "mod", call=False) == "['_kernels.som_train']"
    (tmp_path / "mod" / "tiny_kernel.py").write_text(TINY.replace("a + b", "b + a"))
    assert _uncached_in_a_process(cache, tmp_path / "mod", call=False) == \
        "['tiny_kernel.add', '_kernels.som_train']"


def test_the_line_comes_when_kernels_compile_and_not_after(tmp_path, capsys, monkeypatch):
    src = _nifti(tmp_path / "vol.nii.gz", _volume())
    monkeypatch.setattr(_numba_cache, "uncached", lambda kernels: ["_kernels.som_train"])
    assert main(["segment", str(src), "-o", str(tmp_path / "a.nii.gz"), "--k", "3"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith(LINE + " (1 of 4 not cached for this tagcast): this run takes up "
                             "to a few minutes longer; "), err
    assert sum(LINE in line for line in err) == 1
    monkeypatch.undo()
    # the run above compiled (or loaded) every kernel a segmentation calls: now all cached
    assert _numba_cache.uncached(compile_notice.SEGMENT_KERNELS) == [] or \
        _numba_cache.decision == "uncached"
    if _numba_cache.decision != "uncached":
        assert main(["segment", str(src), "-o", str(tmp_path / "b.nii.gz"), "--k", "3"]) == 0
        assert not any("numba" in line for line in capsys.readouterr().err.splitlines())


def test_a_refused_run_says_nothing_about_compiling(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(_numba_cache, "uncached", lambda kernels: ["x"])
    src = _nifti(tmp_path / "vol.nii.gz", _volume())
    assert main(["segment", str(src), "-o", str(tmp_path / "a.png"), "--k", "3"]) == 2
    err = capsys.readouterr().err
    assert "numba" not in err and err.startswith("tagcast: error: ")


def test_the_dask_line_comes_before_the_cluster_starts(tmp_path, capsys, monkeypatch):
    pytest.importorskip("distributed")
    from tagcast import dask_engine

    def no_cluster(opts):
        raise TagcastError("no cluster in this test")

    monkeypatch.setattr(_numba_cache, "uncached", lambda kernels: [f"{m}.{n}" for m, n in kernels])
    monkeypatch.setattr(dask_engine, "dask_client", no_cluster)
    src = _nifti(tmp_path / "vol.nii.gz", _volume())
    out = str(tmp_path / "a.nii.gz")
    assert main(["segment", str(src), "-o", out, "--engine", "dask"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith(WORKERS_LINE + " (5 of 5 not cached") and \
        err[1] == "tagcast: error: no cluster in this test", err
    # a remote scheduler's workers have caches of their own: nothing is said about them
    assert main(["segment", str(src), "-o", out, "--engine", "dask", "--scheduler",
                 "tcp://127.0.0.1:1"]) == 2
    assert not any("numba" in line for line in capsys.readouterr().err.splitlines())


def test_grow_says_it_too(tmp_path, capsys, monkeypatch):
    """`tagcast grow`'s first run: 21 s instead of 3.2 s on a 24×24×16 volume, nothing said."""
    import nibabel as nib

    src = _nifti(tmp_path / "vol.nii.gz", _volume())
    seeds = np.zeros((24, 24, 24), np.uint8)
    seeds[8, 8, 8], seeds[18, 18, 18], seeds[1, 22, 1] = 1, 2, 3
    nib.save(nib.Nifti1Image(seeds, np.diag([2.0, 2.0, 2.0, 1.0])), str(tmp_path / "s.nii.gz"))
    argv = ["grow", str(src), "--seeds", str(tmp_path / "s.nii.gz"), "--background", "3"]
    monkeypatch.setattr(_numba_cache, "uncached", lambda kernels: [n for _, n in kernels])
    # grow's stderr is empty on success unless it is a terminal (its percentage is terminal-only)
    assert main(argv + ["-o", str(tmp_path / "a.nii.gz")]) == 0
    assert "numba" not in capsys.readouterr().err
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    assert main(argv + ["-o", str(tmp_path / "b.nii.gz")]) == 0
    err = [ln for ln in capsys.readouterr().err.splitlines() if "numba" in ln]
    assert len(err) == 1 and err[0].startswith(
        "grow: compiling the seed grower's numba kernels first (6 of 6 not cached for this "
        "tagcast)"), err
    monkeypatch.undo()
    assert _numba_cache.uncached(compile_notice.GROW_KERNELS) == [] or \
        _numba_cache.decision == "uncached"           # that run cached them: the next says nothing


@pytest.mark.parametrize("method,count", [("adaptive", 3), ("growcut", 3),
                                          ("adaptive-walk", 6)])
def test_grows_note_counts_only_its_own_methods_kernels(tmp_path, capsys, monkeypatch, method,
                                                        count):
    """An ``--method adaptive`` user's note counts the flood's kernels only, not the walk's
    (session 12): each method's note lists what that method's first grow compiles."""
    import nibabel as nib

    src = _nifti(tmp_path / "vol.nii.gz", _volume())
    seeds = np.zeros((24, 24, 24), np.uint8)
    seeds[8, 8, 8], seeds[18, 18, 18], seeds[1, 22, 1] = 1, 2, 3
    nib.save(nib.Nifti1Image(seeds, np.diag([2.0, 2.0, 2.0, 1.0])), str(tmp_path / "s.nii.gz"))
    asked = []
    monkeypatch.setattr(_numba_cache, "uncached",
                        lambda kernels: asked.append(tuple(kernels)) or [n for _, n in kernels])
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    assert main(["grow", str(src), "--seeds", str(tmp_path / "s.nii.gz"), "--background", "3",
                 "--method", method, "-o", str(tmp_path / "a.nii.gz")]) == 0
    err = [ln for ln in capsys.readouterr().err.splitlines() if "numba" in ln]
    assert len(err) == 1 and f"({count} of {count} not cached" in err[0], err
    assert asked == [compile_notice.grow_kernels(method)]
    walk = set(compile_notice.WALK_KERNELS)
    assert (walk <= set(asked[0])) == (method == "adaptive-walk")


def test_each_method_has_its_kernel_list_and_the_default_is_the_walks():
    from tagcast.segmentation.grow_methods import DEFAULT_METHOD, METHODS

    assert compile_notice.grow_kernels() == compile_notice.GROW_KERNELS == \
        compile_notice.grow_kernels(DEFAULT_METHOD)
    # every method up to session 12's candidates has its own list (one added later gets the
    # heap flood's two: its note may under-count, never come back on every run)
    assert {"adaptive", "geodesic", "growcut", "blobs", "sobel-watershed", "auto", "vote",
            "adaptive-lone", "adaptive-selftrain", "adaptive-walk", "adaptive-bgedge",
            "adaptive-agree", "adaptive-basin", "adaptive-fill"} <= \
        set(compile_notice._METHOD_KERNELS) & set(METHODS)
    assert compile_notice.grow_kernels("sobel-watershed") == ()   # scikit-image's: nothing
    assert [n for _, n in compile_notice.grow_kernels("no such method")] == \
        ["push_seeds", "heap_pop"]
    assert len(compile_notice.every_grow_kernel()) == 7


def test_the_edit_tabs_note_asks_for_its_methods_kernels(monkeypatch):
    from tagcast.viewer.editor import grow_preview

    asked = []
    monkeypatch.setattr(_numba_cache, "uncached",
                        lambda kernels: asked.append(len(kernels)) or [n for _, n in kernels])
    assert grow_preview.compile_note("adaptive") == "first grow: compiling kernels"
    assert grow_preview.compile_note(None) == "first grow: compiling kernels"
    assert grow_preview.compile_note("sobel-watershed") == ""     # nothing of ours compiles
    assert asked == [3, 6, 0]


def test_render_says_it_too(tmp_path, capsys, monkeypatch):
    """`tagcast render` of a small CT + labels: 26 s instead of 4.3 s with a cold cache."""
    import nibabel as nib

    src = _nifti(tmp_path / "vol.nii.gz", _volume())
    lab = (_volume() > 500).astype(np.uint8)
    nib.save(nib.Nifti1Image(lab, np.diag([2.0, 2.0, 2.0, 1.0])), str(tmp_path / "lab.nii.gz"))
    monkeypatch.setattr(_numba_cache, "uncached", lambda kernels: [n for _, n in kernels])
    argv = ["render", str(src), "--labels", str(tmp_path / "lab.nii.gz"), "--size", "64x64", "-o"]
    # render's stderr stays empty on success unless it is a terminal (scripts and the viewer
    # tests read an empty stderr as success)
    assert main(argv + [str(tmp_path / "x.png")]) == 0
    assert "numba" not in capsys.readouterr().err
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    assert main(argv + [str(tmp_path / "y.png")]) == 0 and (tmp_path / "y.png").exists()
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("render: compiling the renderer's numba kernels first (3 of 3 not "
                             "cached for this tagcast)"), err
    monkeypatch.undo()
    assert _numba_cache.uncached(compile_notice.render_kernels(True)) == [] or \
        _numba_cache.decision == "uncached"           # that run cached them: the next says nothing


def test_no_writable_cache_says_every_run(monkeypatch):
    monkeypatch.setattr(_numba_cache, "decision", "uncached")
    lines = []

    class Err:
        write = lines.append

    assert compile_notice.say_if_compiling(compile_notice.SEGMENT_KERNELS, err=Err())
    assert lines[0].startswith(LINE + " (4 of 4 not cached") and \
        lines[0].endswith("they are compiled again on each run (no writable cache folder)\n")
    assert len(lines) == 1
