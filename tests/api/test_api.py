"""The Python API: the same pictures as the CLI, arrays accepted, one context reused, bounded."""

from __future__ import annotations

import resource
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

import tagcast
from tagcast.errors import TagcastError
from tests.waiting import HANG_S


def _phantom():
    ct = np.full((40, 36, 32), -1000, np.int16)
    ct[6:34, 6:30, 4:28] = 40
    ct[10:20, 10:26, 8:24] = 60
    seg = np.zeros(ct.shape, np.uint8)
    seg[10:20, 10:26, 8:24] = 3
    seg[20:30, 10:26, 8:24] = 7
    seg[12:16, 26:30, 10:20] = 9
    return ct, seg


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "tagcast", *map(str, args)], capture_output=True,
                          text=True, timeout=HANG_S)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    import nibabel as nib

    d = tmp_path_factory.mktemp("api")
    ct, seg = _phantom()
    affine = np.diag([1.5, 1.5, 2.0, 1.0])
    nib.save(nib.Nifti1Image(ct, affine), d / "ct.nii.gz")
    nib.save(nib.Nifti1Image(seg, affine), d / "seg.nii.gz")
    (d / "names.json").write_text(
        '{"format": "tagcast-lut", "version": 1, "objects": ['
        '{"label": 3, "name": "liver", "rgba": [0.8, 0.3, 0.2, 0.6]},'
        '{"label": 7, "name": "kidney_left", "rgba": [0.2, 0.5, 0.9, 0.7]},'
        '{"label": 9, "name": "aorta", "rgba": [0.9, 0.1, 0.1, 0.9]}]}')
    return d


CASES = [
    ([], {}),
    (["--mode", "membership", "--focus", "7,9", "--azimuth", "30", "--elevation", "20"],
     dict(mode="membership", focus=[7, 9], azimuth=30, elevation=20)),
    (["--focus", "liver,aorta", "--object-mode", "3=iso", "--view", "left", "--zoom", "1.4"],
     dict(focus=["liver", "aorta"], object_modes={3: "iso"}, view="left", zoom=1.4)),
    (["--mode", "nearest", "--shading", "off", "--context", "on", "--tf", "soft-tissue",
      "--background", "0.1,0.2,0.3"],
     dict(mode="nearest", shading=False, context=True, tf="soft-tissue", background=(0.1, 0.2, 0.3))),
]


@pytest.mark.parametrize("cli_args,api_kw", CASES, ids=["default", "focus-angles", "names-iso", "tf-context"])
def test_render_equals_the_cli_pixel_for_pixel(gl_ctx, files, tmp_path, cli_args, api_kw):
    out = tmp_path / "cli.png"
    res = _cli("render", files / "ct.nii.gz", "--labels", files / "seg.nii.gz", "--lut",
               files / "names.json", "--size", "96x80", *cli_args, "-o", out)
    assert res.returncode == 0, res.stderr
    vol = tagcast.load_volume(files / "ct.nii.gz")
    labels = tagcast.load_labels(files / "seg.nii.gz", like=vol)
    img = tagcast.render(vol, labels, lut=files / "names.json", size=(96, 80), **api_kw)
    cli = np.asarray(Image.open(out).convert("RGBA"))
    assert img.shape == cli.shape == (80, 96, 4)
    assert np.array_equal(img, cli)
    assert (img[..., :3] != img[0, 0, :3]).any(axis=-1).sum() > 200   # not an empty picture


def test_arrays_with_spacing_and_label_values(gl_ctx):
    ct, seg = _phantom()
    both = tagcast.render(ct, seg, spacing=(1.5, 1.5, 2.0), size=(64, 64), shading=False)
    only7 = tagcast.render(ct, seg, spacing=(1.5, 1.5, 2.0), size=(64, 64), shading=False, focus=[7])
    seg7 = np.where(seg == 7, 7, 0).astype(np.uint8)
    alone = tagcast.render(ct, seg7, spacing=(1.5, 1.5, 2.0), size=(64, 64), shading=False)
    assert not np.array_equal(both, only7)
    assert np.array_equal(only7, alone)       # hiding by focus = the object alone in the volume


def test_bad_arguments_are_tagcast_errors(gl_ctx):
    ct, seg = _phantom()
    with pytest.raises(TagcastError, match="3D numeric array"):
        tagcast.render(np.zeros((4, 4)))
    with pytest.raises(TagcastError, match="grid"):
        tagcast.render(ct, seg[:-1])
    with pytest.raises(TagcastError, match="does not occur"):
        tagcast.render(ct, seg, focus=[5])
    with pytest.raises(TagcastError, match="no object of that name"):
        tagcast.render(ct, seg, focus=["spleen"])
    with pytest.raises(TagcastError, match="azimuth"):
        tagcast.render(ct, seg, azimuth=float("nan"))
    with pytest.raises(TagcastError, match="unknown transfer function"):
        tagcast.render(ct, seg, tf="purple")


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _live_gl_objects(ctx) -> dict[str, int]:
    """How many textures, buffers, framebuffers, renderbuffers, vertex arrays and programs exist
    in ``ctx``: Mesa hands out increasing names, so probe every name below a fresh one."""
    import os

    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    from OpenGL import GL

    ctx.__enter__()  # current (no __exit__: on EGL it would leave no context current at all)
    fresh = {"texture": ctx.texture((1, 1), 1), "buffer": ctx.buffer(b"1234"),
             "renderbuffer": ctx.renderbuffer((1, 1))}
    fresh["framebuffer"] = ctx.framebuffer(color_attachments=[fresh["renderbuffer"]])
    top = {k: o.glo for k, o in fresh.items()}
    _ = ctx.error  # PyOpenGL would raise a GL error moderngl left pending
    checks = {"texture": GL.glIsTexture, "buffer": GL.glIsBuffer, "renderbuffer": GL.glIsRenderbuffer,
              "framebuffer": GL.glIsFramebuffer}
    counts = {k: sum(bool(checks[k](n)) for n in range(1, top[k])) for k in checks}
    counts["program"] = sum(bool(GL.glIsProgram(n)) for n in range(1, 4096))
    for o in (fresh["framebuffer"], fresh["renderbuffer"], fresh["texture"], fresh["buffer"]):
        o.release()
    return counts


def test_a_hundred_renders_grow_neither_rss_nor_gl_objects(gl_ctx):
    from tagcast.renderer.context import headless_context

    ct, seg = _phantom()
    ctx = headless_context()
    for _ in range(5):
        tagcast.render(ct, seg, size=(48, 48))
    objects0, rss0 = _live_gl_objects(ctx), _rss_mb()
    for i in range(100):
        tagcast.render(ct, seg, size=(48, 48), azimuth=i * 3.6)
    assert _live_gl_objects(ctx) == objects0
    assert _rss_mb() - rss0 < 40, (rss0, _rss_mb())


def test_version_agrees_with_the_cli():
    res = _cli("--version")
    assert res.stdout.split()[-1] == tagcast.__version__


def test_the_examples_in_docs_api_md_run(gl_ctx):
    import doctest
    from pathlib import Path

    doc = Path(__file__).resolve().parents[2] / "docs" / "api.md"
    result = doctest.testfile(str(doc), module_relative=False,
                              optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 10 and result.failed == 0, result
