"""`tagcast grow` (it did not), `render` and `convert` print what the labels' reader noticed (here a DICOM
SEG read with ``--seg-overlap first``: the lower segment keeps each shared voxel) as
``tagcast: warning: …`` on stderr, the same line `tagcast stats` and `view` print — the user
learns that the objects are not quite the file's (note9, 'Formats': grow, render and convert
did not print the labels' reader warnings)."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.cli.main import main

from tests.io.test_dicom_seg import _box, _write_seg, ct_series  # noqa: F401

RULE = "rule 'first'"


@pytest.fixture
def overlapping(ct_series, tmp_path):  # noqa: F811
    geo, _ = ct_series
    seg = _write_seg(tmp_path / "o.dcm", geo, [(2, 1, _box((0, 0), (3, 2))), (1, 1, _box((2, 1), (5, 3)))],
                     segments=[(1, "a", None), (2, "b", None)])
    return tmp_path / "ct", seg


def _warned(capsys) -> list[str]:
    return [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("tagcast: warning:")]


def test_stats_prints_it(overlapping, capsys):          # the reference: it always did
    ct, seg = overlapping
    assert main(["stats", str(seg), "--image", str(ct), "--seg-overlap", "first", "--no-surface"]) == 0
    assert any(RULE in ln for ln in _warned(capsys))


def test_grow_prints_the_seeds_reader_warning(overlapping, tmp_path, capsys):
    ct, seg = overlapping
    out = tmp_path / "grown.nii.gz"
    assert main(["grow", str(ct), "--seeds", str(seg), "-o", str(out), "--seg-overlap", "first"]) == 0
    said = [ln for ln in _warned(capsys) if RULE in ln]
    assert len(said) == 1 and f"--seeds {seg}:" in said[0], said   # which of its label inputs
    assert out.exists()


def test_convert_prints_the_labels_reader_warning(overlapping, tmp_path, capsys):
    pytest.importorskip("zarr")
    ct, seg = overlapping
    out = tmp_path / "ct.ome.zarr"
    assert main(["convert", str(ct), "--labels", str(seg), "-o", str(out),
                 "--seg-overlap", "first"]) == 0
    assert any(RULE in ln for ln in _warned(capsys))


def test_render_prints_the_labels_reader_warning(overlapping, tmp_path, capsys, gl_ctx):
    ct, seg = overlapping
    out = tmp_path / "shot.png"
    assert main(["render", str(ct), "--labels", str(seg), "-o", str(out), "--size", "64x64",
                 "--seg-overlap", "first"]) == 0
    assert any(RULE in ln for ln in _warned(capsys))
    assert np.asarray(out.stat().st_size) > 0
