"""The intensity upload's R16 texels are the same whatever the source's memory layout: each
slab converter (unit-stride rows, tiles, texel by texel) gives the reference formula's values."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tagcast.renderer import textures
from tagcast.renderer.textures import _intensity_texels, upload_slabs


def _reference(block, lo, hi):
    """(Z, Y, X) texels of an (X, Y, Z) block by the formula in numpy (float32, +0.5, clip)."""
    scale = np.float32(65535.0 / (hi - lo))
    v = (block.astype(np.float32) - np.float32(lo)) * scale + np.float32(0.5)
    return np.clip(v, 0, 65535).astype(np.uint16).transpose(2, 1, 0)


def _layouts(a):
    """``a``'s voxels in C and Fortran order, with each combination of axes reversed, and in
    a permuted order."""
    for order, flips in itertools.product("CF", itertools.product((False, True), repeat=3)):
        sl = tuple(slice(None, None, -1) if f else slice(None) for f in flips)
        stored = np.array(a[sl], order=order)         # the file's bytes
        yield f"{order}{''.join('r' if f else '-' for f in flips)}", stored[sl]   # canonical view
    # axes stored y slowest, then z, x fastest (neither C nor F): the texel-by-texel converter
    yield "yzx", np.ascontiguousarray(a.transpose(1, 2, 0)).transpose(2, 0, 1)


@pytest.mark.parametrize("dtype", [np.int16, np.uint16, np.float32])
def test_every_layout_gives_the_reference_texels(dtype, monkeypatch):
    monkeypatch.setattr(textures, "SLAB_VOXELS", 1500)    # several boxes, thin ones across x too
    rng = np.random.default_rng(5)
    a = rng.integers(-1200, 3000, size=(37, 23, 19)).astype(dtype)
    lo, hi = -1000.0, 2000.0                               # values beyond both ends: clipped
    want = _reference(a, lo, hi)
    convert = _intensity_texels(lo, hi)
    for name, view in _layouts(a):
        assert np.array_equal(view, a), name
        got = np.zeros(want.shape, np.uint16)
        for box in upload_slabs(view):
            block = view[box]
            x, y, z = (s.indices(n)[0] for s, n in zip(box, view.shape))
            w, h, d = block.shape
            got[z:z + d, y:y + h, x:x + w] = convert(block.transpose(2, 1, 0))
        assert np.array_equal(got, want), name
