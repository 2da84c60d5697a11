"""The compiled 2×2×2 label halving (``tagcast.model._pyramid_kernels``) gives the numpy rule's
IDs voxel for voxel: odd edges, uint8 and uint16 IDs, C, Fortran and flipped layouts, a rank
whose ID 0 is not the lowest; and it makes no slab-sized scratch (traced allocations)."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from tagcast.model import pyramid
from tagcast.model.pyramid import downsample_labels, label_priority


def _numpy_rule(ids, rank):
    """The rule as pyramid.py computed it before the kernel: pad with ID 0, rank, block max."""
    a = np.asarray(ids)
    inverse = np.zeros(int(np.asarray(rank).max()) + 1, a.dtype)
    inverse[rank] = np.arange(len(rank), dtype=a.dtype)
    r = np.take(rank, pyramid._pad_even(a, fill=0))
    return inverse[pyramid._blocks(r).max(axis=-1)]


def _ids(shape, n, dtype, seed):
    rng = np.random.default_rng(seed)
    ids = rng.integers(0, n, size=shape).astype(dtype)
    ids[: shape[0] // 2] = rng.integers(0, 2, size=(shape[0] // 2,) + shape[1:])   # runs of 0/1
    return ids


@pytest.mark.parametrize("shape", [(9, 7, 5), (8, 6, 4), (65, 3, 33), (1, 1, 1)])
@pytest.mark.parametrize("dtype,n", [(np.uint8, 6), (np.uint16, 700)])
@pytest.mark.parametrize("layout", ["C", "F", "flipped"])
def test_the_kernel_gives_the_numpy_rules_ids(shape, dtype, n, layout):
    ids = _ids(shape, n, dtype, seed=sum(shape) + n)
    rank = label_priority(np.bincount(ids.ravel(), minlength=n))
    want = _numpy_rule(ids, rank)
    arr = np.asfortranarray(ids) if layout == "F" else ids[::-1, :, ::-1].copy()[::-1, :, ::-1] \
        if layout == "flipped" else ids
    got = downsample_labels(arr, rank)
    assert got.dtype == ids.dtype
    np.testing.assert_array_equal(got, want)


def test_a_rank_whose_id_0_is_not_lowest_counts_the_padding_as_id_0():
    ids = np.array([[[1, 2, 2]]], np.uint8)            # 1×1×3: the last block is padded
    rank = np.array([5, 1, 2], np.uint16)              # ID 0 ranks highest here
    np.testing.assert_array_equal(downsample_labels(ids, rank), _numpy_rule(ids, rank))
    assert downsample_labels(ids, rank).ravel().tolist() == [0, 0]


def test_no_slab_sized_scratch():
    ids = _ids((64, 64, 64), 5, np.uint8, seed=1)
    rank = label_priority(np.bincount(ids.ravel(), minlength=5))
    downsample_labels(ids[:4], rank)                    # compiled outside the trace
    tracemalloc.start()
    out = downsample_labels(ids, rank)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    # the output (32³ uint8) and small tables; the numpy rule made ~3 slab copies (≥ 0.4 MB)
    assert peak < out.nbytes + 64 * 1024, peak
