"""tagcast.renderer.refine without a viewer: the plan within a budget, the blocks and their
near-to-far order, pre-filling by replication, label compaction of streamed blocks."""

from __future__ import annotations

import numpy as np
import pytest

from tagcast.errors import TagcastError
from tagcast.model.pyramid import level_shape, texture_bytes
from tagcast.renderer.refine import (block_boxes, block_size, box_slices, compact_block, label_values,
                                     near_to_far, plan_refinement, upsample_nearest, visible_blocks)

SHAPES = [level_shape((400, 300, 200), i) for i in range(4)]


def _bytes(i):
    return texture_bytes(SHAPES[i], ids_dtype=np.uint8, normals=True)


def test_the_plan_takes_the_finest_level_that_fits_with_the_coarse_one():
    quick = int(np.prod(SHAPES[2]))
    plan = plan_refinement(SHAPES, _bytes(0) + _bytes(2), quick_voxels=quick)
    assert (plan.coarse, plan.target, plan.refines) == (2, 0, True)
    plan = plan_refinement(SHAPES, _bytes(0) + _bytes(2) - 1, quick_voxels=quick)
    assert (plan.coarse, plan.target) == (2, 1)            # the coarse level's textures count too
    plan = plan_refinement(SHAPES, _bytes(2), quick_voxels=quick)
    assert (plan.coarse, plan.target, plan.refines) == (2, 2, False)
    assert plan_refinement(SHAPES, 10 ** 12, max_3d=256, quick_voxels=quick).target == 1
    without_labels = plan_refinement(SHAPES, texture_bytes(SHAPES[0]) * 1.2, ids_dtype=None,
                                     quick_voxels=quick)
    assert without_labels.target == 0
    with pytest.raises(TagcastError, match="raise --gpu-budget"):
        plan_refinement(SHAPES, 1000)


def test_the_coarse_level_is_the_finest_quick_one_and_never_finer_than_the_target():
    assert plan_refinement(SHAPES, 10 ** 12, quick_voxels=10 ** 9).coarse == 0
    assert plan_refinement(SHAPES, 10 ** 12, quick_voxels=1).coarse == 3      # none quick: the coarsest
    assert plan_refinement(SHAPES, _bytes(1) + _bytes(3), quick_voxels=1).target == 1


def test_blocks_tile_the_volume_once():
    shape = (70, 33, 20)
    boxes = block_boxes(shape, (32, 16, 16))
    cover = np.zeros(shape, int)
    for b in boxes:
        cover[box_slices(b)] += 1
    assert (cover == 1).all() and len(boxes) == 3 * 3 * 2
    assert block_size((128, 128, 7)) == (128, 128, 64) and block_size((512, 16, 16)) == (64, 16, 16)


def test_visible_blocks_follow_the_brick_visibility():
    boxes = block_boxes((64, 32, 32), (32, 32, 32))
    vis = np.zeros((4, 2, 2), np.uint8)
    vis[3, 1, 0] = 1                                        # a brick of the second block
    assert visible_blocks(boxes, vis, 16).tolist() == [False, True]
    assert visible_blocks(boxes, None, 16).all()


def test_near_to_far_puts_visible_blocks_first_nearest_first():
    boxes = block_boxes((64, 16, 16), (16, 16, 16))         # four blocks along x
    visible = np.array([True, False, True, True])
    eye = np.array([100.0, 8.0, 8.0])                      # on the +x side
    order = near_to_far(boxes, np.eye(4), eye, visible)
    assert order.tolist() == [3, 2, 0, 1]
    assert near_to_far(boxes, np.eye(4), -eye, visible).tolist() == [0, 2, 3, 1]


@pytest.mark.parametrize("shape,factor", [((7, 5, 3), 2), ((9, 8, 13), 4)])
@pytest.mark.parametrize("order", ["F", "C"])
def test_replication_gives_each_voxel_the_coarse_block_covering_it(shape, factor, order):
    levels = int(np.log2(factor))
    coarse_shape = level_shape(shape, levels)
    coarse = np.arange(np.prod(coarse_shape), dtype=np.int32).reshape(coarse_shape)
    fine = upsample_nearest(coarse, factor, shape, order=order)
    assert fine.flags[order + "_CONTIGUOUS"]
    assert fine.shape == shape and fine.dtype == coarse.dtype
    i, j, k = (np.array(v) for v in np.unravel_index(np.arange(np.prod(shape)), shape))
    assert np.array_equal(fine.ravel(), coarse[i // factor, j // factor, k // factor])
    assert set(np.unique(fine)) == set(np.unique(coarse))   # no value is invented


def test_streamed_label_blocks_get_the_compact_ids_of_all_known_values():
    image_label = {"colors": [{"label-value": 7, "rgba": [1, 2, 3, 4]}, {"label-value": 300}],
                   "properties": [{"label-value": 12, "name": "x"}, {"bad": 1}]}
    values = label_values(np.array([0, 300]), image_label)
    assert values.tolist() == [0, 7, 12, 300]
    ids, unknown = compact_block(np.array([[[0, 7, 300, 12, 5]]]), values, np.uint8)
    assert ids.tolist() == [[[0, 1, 3, 2, 0]]] and unknown == 1 and ids.dtype == np.uint8
