"""A saved seed layer (nearly all zeros, int64 as the reader gives it) is handed on without
writing its zeros: the editor's int32 copy, the C-order copy of a flipped (LPS-stored) layer and
the manifest's seed count touch only the pages where seeds are — the whole-layer passes wrote
4 + 2 GB (``np.abs``, ``astype``) and 1.5 GB of masks for a 1 GB CT's layer.  Counted in bytes
(resident pages, traced allocations), never in time; the values are the old ones exactly."""

from __future__ import annotations

import tracemalloc

import numpy as np

from tagcast.io.load import _contiguous_seeds
from tagcast.scene_file import seed_voxels
from tagcast.viewer.actions.scene import _seed_layer

SHAPE = (256, 256, 256)          # 16.8 M voxels: 134 MB as int64


def _resident_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 2 ** 20


def _seeds(dtype=np.int64):
    seeds = np.zeros(SHAPE, dtype)
    seeds[10:14, 20, 30] = 3
    seeds[100, 100:120, 5] = -1              # background
    seeds[200, 3, 3:9] = -1 - 7              # a cut marker of object 7
    if dtype == np.int64:
        seeds[-1, -1, -1] = 2 ** 31          # a value beyond int32: the copy stays int64
    return seeds


def test_the_editors_copy_writes_only_the_seeds():
    seeds = _seeds()
    seeds[-1, -1, -1] = 5
    before = _resident_mb()
    got = _seed_layer(seeds)
    grown = _resident_mb() - before
    assert got.dtype == np.int32
    np.testing.assert_array_equal(got, seeds.astype(np.int32))
    assert grown < 16, grown                  # the int32 copy alone is 67 MB
    wide = _seed_layer(_seeds())
    assert wide.dtype == np.int64 and wide[-1, -1, -1] == 2 ** 31


def test_a_flipped_layer_is_made_c_order_without_writing_its_zeros():
    seeds = _seeds()[::-1, ::-1, :]            # as to_canonical gives an LPS-stored file's
    before = _resident_mb()
    got = _contiguous_seeds(seeds)
    grown = _resident_mb() - before
    assert got.flags.c_contiguous
    np.testing.assert_array_equal(got, np.ascontiguousarray(seeds))
    assert grown < 16, grown                  # a whole copy: 134 MB
    same = _seeds()
    assert _contiguous_seeds(same) is same


def test_the_manifest_counts_seeds_without_full_size_masks():
    seeds = _seeds(np.int16)
    seeds[-1, -1, -1] = 4
    want = int(np.count_nonzero((seeds != 0) & (seeds >= -1)))
    tracemalloc.start()
    got = seed_voxels(seeds)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert got == want == 4 + 20 + 1
    assert peak < seeds.nbytes / 64, peak      # the masks: 3 × 16.8 MB
