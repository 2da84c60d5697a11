"""The CLI's parser and `tagcast render` do not import the segmentation backend or
scipy.ndimage (issue 19 items 3 and 4).

The grow command's ``--method`` choices come from ``tagcast.segmentation.grow_methods`` (names
only); the grow code — scipy.ndimage, the numba grow kernels, the segmentation pipeline — was
imported by every command to build the option list, 0.6-2 s of each first picture on a loaded
machine.  Each check runs in a fresh interpreter and reads its ``sys.modules``.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from tagcast.cli.main import build_parser, main

#: modules of the segmentation backend that only segment / grow need
BACKEND = ("tagcast.segmentation.grow", "tagcast.segmentation.grow_kernels",
           "tagcast.segmentation.grow_models", "tagcast.segmentation.pipeline",
           "tagcast.segmentation.kmeans", "tagcast.segmentation._kernels")


def _modules_after(code: str, tmp_path) -> set[str]:
    """The module names a fresh interpreter holds after running ``code``."""
    script = code + "\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))\n"
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          cwd=tmp_path, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return set(json.loads(done.stdout.strip().splitlines()[-1]))


def test_building_the_parser_imports_no_segmentation_backend(tmp_path):
    mods = _modules_after("from tagcast.cli.main import build_parser\nbuild_parser()", tmp_path)
    assert "tagcast.segmentation.grow_methods" in mods       # the names did come from somewhere
    assert not mods & set(BACKEND), sorted(mods & set(BACKEND))
    assert "scipy.ndimage" not in mods


def test_render_imports_no_segmentation_backend(tmp_path, gl_ctx):
    n = 24
    lab = np.zeros((n, n, n), np.uint8)
    lab[6:18, 6:18, 6:18] = 1
    np.save(tmp_path / "ct.npy", lab.astype(np.float32) * 100.0)
    np.save(tmp_path / "seg.npy", lab)
    code = ("import sys\nfrom tagcast.cli.main import main\n"
            "rc = main(['render', 'ct.npy', '--labels', 'seg.npy', '--mode', 'membership', "
            "'--size', '32x32', '-o', 'o.png'])\nassert rc == 0, rc")
    mods = _modules_after(code, tmp_path)
    assert (tmp_path / "o.png").stat().st_size > 0
    assert not mods & set(BACKEND), sorted(mods & set(BACKEND))
    # the skip codes' distance transform is numba's (bricks._chessboard_distance), not scipy's
    assert "scipy.ndimage" not in mods


def test_grow_method_choices_are_the_backends(capsys):
    from tagcast.segmentation.grow import DEFAULT_METHOD, METHODS

    sub = next(a for a in build_parser()._actions if a.dest == "command" or a.choices and "grow" in a.choices)
    method = next(a for a in sub.choices["grow"]._actions if a.dest == "method")
    assert tuple(method.choices) == METHODS and method.default == DEFAULT_METHOD
    with pytest.raises(SystemExit) as exc:
        main(["grow", "img.nii", "--seeds", "s.nii", "-o", "o.nii", "--method", "nope"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "nope" in err and "adaptive" in err and "Traceback" not in err
