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


def test_a_staged_upload_releases_each_slabs_pages_then_the_map_once(gl_ctx, tmp_path, monkeypatch):
    """Each step of a staged upload releases (and searches for edited pages) only the slab it
    read — the whole map's page table per slab was quadratic — and the map once at the end."""
    from tagcast.model import volume as V
    from tagcast.renderer.textures import VolumeTextures

    path = tmp_path / "v.npy"
    np.save(path, (np.arange(48 * 40 * 32, dtype=np.int16) % 900).reshape(48, 40, 32))
    arr = np.load(path, mmap_mode="c").T[::-1]          # x fastest on disk, x flipped: an LAS file
    spans = []
    real = V._has_private_pages
    monkeypatch.setattr(V, "_has_private_pages",
                        lambda m, start=0, length=None: spans.append(length) or real(m, start, length))
    monkeypatch.setattr(textures, "STAGE_SLAB_VOXELS", 4096)   # several slabs
    tex = VolumeTextures(gl_ctx)
    try:
        st = tex.stage("intensity", arr, lo=0.0, hi=900.0)
        n_slabs = st.slabs_left
        while not st.done:
            st.step(None)
        slab_bytes = max(arr[b].size for b in upload_slabs(arr, 4096)) * 2
        assert n_slabs >= 4 and len(spans) == n_slabs + 1
        assert all(s <= slab_bytes + 2 * 4096 for s in spans[:-1]), spans
        assert spans[-1] >= arr.nbytes
    finally:
        tex.release()
