"""The label-preserving pyramid: never invents labels, keeps thin objects, averages intensity."""

from __future__ import annotations

import numpy as np
import pytest

from tagcast.model.pyramid import (downsample_labels, downsample_levels, downsample_mean,
                                      label_priority, level_affine, level_shape)


def _blocks_of(a):
    nx, ny, nz = (-(-n // 2) * 2 for n in a.shape)
    p = np.zeros((nx, ny, nz), a.dtype)
    p[:a.shape[0], :a.shape[1], :a.shape[2]] = a
    return p.reshape(nx // 2, 2, ny // 2, 2, nz // 2, 2).transpose(0, 2, 4, 1, 3, 5).reshape(nx // 2, ny // 2, nz // 2, 8)


@pytest.mark.parametrize("order", ["C", "F"])
def test_every_coarse_id_is_present_in_its_block(order):
    rng = np.random.default_rng(11)
    ids = rng.integers(0, 6, size=(17, 12, 9)).astype(np.uint8)
    ids = np.asarray(ids, order=order)
    rank = label_priority(np.bincount(ids.ravel(), minlength=6))
    coarse = downsample_labels(ids, rank)
    assert coarse.shape == level_shape(ids.shape, 1) and coarse.dtype == ids.dtype
    blocks = _blocks_of(np.ascontiguousarray(ids))
    for idx in np.ndindex(coarse.shape):
        assert coarse[idx] in blocks[idx]          # never an invented (or averaged) ID


def test_thin_object_survives_every_level_and_background_never_wins():
    ids = np.zeros((64, 64, 64), np.uint8)
    ids[8:56, 8:56, 8:56] = 1                      # a big organ
    ids[30, 10:50, 31] = 2                         # a one-voxel vessel inside it
    ids[2, 2, 2] = 3                               # one voxel alone in the background
    rank = label_priority(np.bincount(ids.ravel()))
    levels = downsample_levels(ids, 5, labels=True, rank=rank)
    for lev in levels:
        assert {1, 2, 3} <= set(np.unique(lev).tolist())   # objects eat background, not the reverse
    mean_ids = downsample_mean(ids.astype(np.float32))  # what averaging would have done
    assert not np.isin(mean_ids, [0, 1, 2, 3]).all()


def test_priority_is_rarity_and_zero_is_lowest():
    rank = label_priority(np.array([1000, 50, 500, 50]))
    assert rank[0] == 0 and rank[1] > rank[2] and rank[3] > rank[2] and len(set(rank.tolist())) == 4


def test_mean_and_affine():
    data = np.arange(4 * 4 * 2, dtype=np.int16).reshape(4, 4, 2)
    m = downsample_mean(data)
    assert m.shape == (2, 2, 1) and m[0, 0, 0] == int(np.rint(data[:2, :2, :2].mean()))
    odd = downsample_mean(np.ones((3, 5, 7), np.float32) * 2.5)
    assert odd.shape == (2, 3, 4) and np.all(odd == 2.5)
    aff = np.diag([0.5, 1.0, 2.0, 1.0])
    aff[:3, 3] = [10, 20, 30]
    a2 = level_affine(aff, 2)
    # coarse voxel 0 of level 2 is the centre of fine voxels 0..3
    assert np.allclose(a2 @ [0, 0, 0, 1], aff @ [1.5, 1.5, 1.5, 1])
    assert np.allclose(np.diag(a2)[:3], [2.0, 4.0, 8.0])
