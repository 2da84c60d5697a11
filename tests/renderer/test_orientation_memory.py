"""Every orientation and memory order is first-class (issue 19, item 1).

A scanner writes LPS; a file may hold its axes in any order.  Reoriented to RAS+ the memory-mapped
voxels are a view with negative or permuted strides.  Each start-up pass (value range, label
counts and compaction, brick occupancy, skip cells, intensity ranges, the pyramid's levels, the
texture uploads, the membership normals) must work on those strides — allocating a few slabs at
most, never a copy of the volume — and the pictures must equal those of the same canonical
voxels held in memory in C order.
"""

from __future__ import annotations

import tracemalloc

import nibabel as nib
import numpy as np
import pytest

from tagcast.io import load_labels, load_volume
from tagcast.model import layout, pyramid
from tagcast.model.labels import labels_from_array
from tagcast.model.render_settings import RenderSettings
from tagcast.model.volume import Volume, file_mapping
from tagcast.renderer import textures as textures_mod
from tagcast.renderer.bricks import BrickOccupancy, intensity_ranges
from tagcast.renderer.renderer import OffscreenRenderer, render_image
from tagcast.renderer.skip_cells import SkipCells

from tests.renderer.test_render_modes import camera_for, flat_lut

SHAPE = (120, 100, 80)          # canonical (x, y, z): 0.96 M voxels
SLAB = 1 << 12                  # voxels per slab of every pass here: ~230 slabs a volume

#: how each case is stored: the orientation letters and the order of the disk's axes —
#: "F" as NIfTI stores (x fastest), "C" with the disk's axes reversed (the canonical x slowest)
CASES = [("LPS", "F"), ("LAS", "F"), ("LPS", "C"), ("RAS", "C"), ("RAS", "F")]


def _canonical():
    """The canonical (RAS) CT and labels: a body, an organ, a thin vessel, 4 labels."""
    x, y, z = np.meshgrid(*[np.linspace(-1, 1, n, dtype=np.float32) for n in SHAPE],
                          indexing="ij", sparse=True)
    lab = np.zeros(SHAPE, np.uint8)
    lab[np.broadcast_to(x ** 2 + y ** 2 + 0.5 * z ** 2 < 0.6, SHAPE)] = 1
    lab[np.broadcast_to((x - 0.2) ** 2 + (y + 0.1) ** 2 + z ** 2 < 0.12, SHAPE)] = 2
    lab[np.broadcast_to((x + 0.35) ** 2 + y ** 2 < 0.01, SHAPE)] = 3
    ct = (lab.astype(np.int16) * 250 - 900 + (np.arange(SHAPE[2]) % 7).astype(np.int16))
    return ct, lab


def _save_stored(tmp_path, code, order, ct, lab):
    """Write ct/lab stored in orientation ``code`` and disk axis order ``order``; the files'
    canonical RAS view is ``ct``/``lab`` again."""
    flip = [slice(None, None, -1) if c in "LP" else slice(None) for c in code]
    aff = np.eye(4)
    for a, c in enumerate(code):
        if c in "LP":     # voxel 0 at the far side: x_world = -(i - (n - 1))
            aff[a, a], aff[a, 3] = -1.0, SHAPE[a] - 1.0
    paths = []
    for name, arr in (("ct", ct), ("lab", lab)):
        disk, disk_aff = arr[tuple(flip)], aff
        if order == "C":
            disk, disk_aff = disk.transpose(2, 1, 0), aff[:, [2, 1, 0, 3]]
        img = nib.Nifti1Image(np.asfortranarray(disk), disk_aff)
        img.set_sform(disk_aff, code=1)
        path = tmp_path / f"{name}_{code}_{order}.nii"
        nib.save(img, str(path))
        paths.append(path)
    return paths


@pytest.fixture(scope="module")
def canonical():
    return _canonical()


@pytest.fixture
def small_slabs(monkeypatch):
    monkeypatch.setattr(layout, "SLAB_VOXELS", SLAB)
    monkeypatch.setattr(textures_mod, "SLAB_VOXELS", SLAB)
    monkeypatch.setattr(pyramid, "SLAB_PLANES", 2)


def _load(tmp_path, code, order, ct, lab):
    vpath, lpath = _save_stored(tmp_path, code, order, ct, lab)
    vol = load_volume(vpath)
    return vol, load_labels(lpath, like=vol)


def _peak(fn):
    """(result, tracemalloc peak bytes) of ``fn()``."""
    tracemalloc.start()
    try:
        out = fn()
        return out, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("code,order", CASES)
def test_the_canonical_view_is_a_view_with_the_files_strides(tmp_path, canonical, code, order):
    ct, lab = canonical
    vol, labels = _load(tmp_path, code, order, ct, lab)
    for arr, want in ((vol.data, ct), (labels.ids, lab)):
        assert file_mapping(arr) is not None                     # no copy at load
        assert np.array_equal(arr, want)
        negative = [a for a in range(3) if arr.strides[a] < 0]
        assert negative == [a for a, c in enumerate(code) if c in "LP"]
        assert layout.slow_axis(arr) == (2 if order == "F" else 0)


@pytest.mark.parametrize("code,order", CASES)
def test_start_up_passes_allocate_slabs_not_the_volume(gl_ctx, tmp_path, canonical, small_slabs,
                                                       code, order):
    """tracemalloc peak of each pass ≤ a bound set by the slab size (SLAB voxels × its
    bytes), not by the volume: the volume here is ~120 slabs, a copy of it fails every bound."""
    ct, lab = canonical
    vol, labels = _load(tmp_path, code, order, ct, lab)
    ids, data = labels.ids, vol.data
    fixed = 1 << 17                            # tables, grids and the interpreter's own
    general = 4 * SLAB * 8                     # a few slabs in the widest scratch (8 bytes)
    planes = 8 * 2 * ids.size // ids.shape[layout.slow_axis(ids)]   # the pyramid's 2-plane slab
    occ = BrickOccupancy(ids, 16, n_ids=labels.n_ids)     # warms the kernels
    SkipCells(ids, 8, n_ids=labels.n_ids)
    passes = {
        "value range": (lambda: Volume(data, vol.spacing, vol.affine).value_range(), 0),
        "label counts": (lambda: labels.counts(), 0),
        "label compaction": (lambda: labels_from_array(ids, affine=vol.affine, spacing=vol.spacing), 0),
        "brick occupancy": (lambda: BrickOccupancy(ids, 16, n_ids=labels.n_ids), 0),
        # its output: per cell a code, and the several-ID cells' (sub-cell, ID) keys
        "skip cells": (lambda: SkipCells(ids, 8, n_ids=labels.n_ids), "keys"),
        # the same scan collecting the brick occupancy too (the renderer's one pass)
        "skip cells + occupancy": (lambda: SkipCells(ids, 8, n_ids=labels.n_ids, brick=16), "keys"),
        "intensity ranges": (lambda: intensity_ranges(data, -900, 0), 0),
        # the level itself (1/8 of the voxels) is the pass's output, not scratch
        "pyramid intensity": (lambda: pyramid.downsample_mean(data), "level"),
        "pyramid labels": (lambda: pyramid.downsample_labels(ids, pyramid.label_priority(labels.counts())),
                           "level"),
    }
    with OffscreenRenderer(vol, None, (32, 32), ctx=gl_ctx) as off:
        tex = off.renderer.textures
        passes["intensity upload"] = (lambda: tex.set_intensity(data, -900.0, 0.0), 0)
        passes["ID upload"] = (lambda: tex.set_ids(ids), 0)
        passes["normals (CPU)"] = (lambda: tex.set_normals_from_labels(
            ids, uniform=occ.uniform_bricks(), method="cpu"), 0)
        for fn, _ in passes.values():          # warm-up (numba compiles for these strides)
            fn()
        over = {}
        for name, (fn, output) in passes.items():
            result, peak = _peak(fn)
            bound = fixed + general
            if output == "keys":
                bound += 2 * result.keys.nbytes + result.single.nbytes
            elif output == "level":
                bound = fixed + planes + result.nbytes
            assert bound < ids.nbytes, name          # a copy of the labels would break it
            if peak > bound:
                over[name] = (peak, bound)
    assert not over, over


def _ras_copy(vol, labels):
    """The same canonical voxels held in memory in C order."""
    v = Volume(np.ascontiguousarray(vol.data), vol.spacing, vol.affine)
    lab = labels_from_array(np.ascontiguousarray(labels.ids), affine=labels.affine, spacing=labels.spacing)
    return v, lab


@pytest.mark.parametrize("code,order", [("LPS", "F"), ("LAS", "C")])
def test_flipped_and_permuted_files_render_like_ras_in_memory(gl_ctx, tmp_path, canonical, code, order):
    ct, lab = canonical
    vol, labels = _load(tmp_path, code, order, ct, lab)
    ref_vol, ref_lab = _ras_copy(vol, labels)
    assert ref_vol.data.flags.c_contiguous and not vol.data.flags.c_contiguous
    lut = flat_lut(ref_lab, alpha=0.7)
    cam = camera_for(ref_vol, azimuth=30, elevation=20)
    for settings in (RenderSettings(mode="membership", shading=True),
                     RenderSettings(mode="snap", shading=False),
                     RenderSettings(mode="baseline", shading=False)):
        a = render_image(ref_vol, ref_lab, lut, cam, settings, (64, 64), ctx=gl_ctx)
        b = render_image(vol, labels, lut, cam, settings, (64, 64), ctx=gl_ctx)
        assert a[..., :3].any()
        assert np.array_equal(a, b), settings.mode


def test_converting_a_flipped_file_map_to_ome_zarr_copies_chunks_not_the_volume(tmp_path, canonical):
    """dask named its array by a hash of the content, which pickled the whole (flipped, so
    non-contiguous) volume: a full copy per converted array (15 GB peak at 4 GB + labels)."""
    pytest.importorskip("dask")
    pytest.importorskip("ome_zarr")
    from tagcast.io.zarr_io import write_ome_zarr

    ct, lab = canonical
    vol, _ = _load(tmp_path, "LPS", "F", ct, lab)
    assert vol.data.strides[0] < 0
    write_ome_zarr(tmp_path / "warm.zarr", vol, None, chunks=32, n_levels=2)
    _, peak = _peak(lambda: write_ome_zarr(tmp_path / "v.zarr", vol, None, chunks=32, n_levels=2))
    assert peak < vol.data.nbytes, peak          # measured 1.05 MB; 6.7 MB with the hash
