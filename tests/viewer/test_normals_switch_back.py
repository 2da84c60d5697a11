"""Switching the viewer's normals to ``membership_computed`` or ``intensity`` while a multiscale
OME-Zarr refines (blocks of the target level) or the brick cache loads (bricks of finer levels),
and back to ``membership``: the picture is a fresh render with stored normals, pixel for pixel
— blocks and bricks loaded meanwhile get their stored normals (issue 18's list: "bricks loaded
meanwhile without stored normals"; the refinement keeps their regions for the normals pass,
the brick cache stores every brick's normals whatever the mode)."""

from __future__ import annotations

import time

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.scene_open import open_scene  # noqa: E402
from tagcast.viewer.actions import render_settings  # noqa: E402

from tests.viewer import test_refine_viewer as refine  # noqa: E402
from tests.viewer import test_zoom_cache_viewer as zoom  # noqa: E402

OTHERS = ("membership_computed", "intensity")


@pytest.fixture(scope="module")
def zarr_image(tmp_path_factory):
    return refine._write(tmp_path_factory.mktemp("switch") / "img.ome.zarr", chunks=16)


def _shaded(frame, st, normals_from):
    render_settings.set_setting(st, shading=True)
    render_settings.set_setting(st, normals_from=normals_from)


@pytest.mark.parametrize("other", OTHERS)
def test_blocks_refined_under_another_normal_source_get_stored_normals(gl_ctx, zarr_image, other):
    opened = open_scene(zarr_image, budget_mb=refine._budget_mb(np.prod(refine.SHAPE)),
                        quick_voxels=20_000, brick_cache=False)
    ref = opened.refinement
    assert (ref.plan.coarse, ref.plan.target) == (2, 0)
    frame, st = refine._frame(gl_ctx, opened, shading=True)
    try:
        frame.render_3d(refine.SIZE)              # the coarse level, stored normals built
        _shaded(frame, st, other)
        frames = 0
        while ref.active and frames < 500:        # every block of level 0 arrives meanwhile
            frame.render_3d(refine.SIZE)
            frames += 1
            time.sleep(0.002)
        assert ref.done and frames > 1
        render_settings.set_setting(st, normals_from="membership")
        frame.render_3d(refine.SIZE)
        back = frame.view3d_pixels().copy()
        assert np.array_equal(back, refine._fresh_pixels(gl_ctx, zarr_image, 0, st))
    finally:
        frame.release()


def _brick_cache_pixels(gl_ctx, zarr_image, first):
    """The zoomed-in picture after the bricks were loaded under normals ``first``, then
    ``membership``; and how many bricks of each level were resident."""
    opened = open_scene(zarr_image, budget_mb=zoom.BUDGET_MB, quick_voxels=20_000, brick_cache=True)
    opened.refinement.options.update(brick=16, loads_per_frame=4)
    frame, st = zoom._frame(gl_ctx, opened)
    try:
        _shaded(frame, st, first)
        zoom._pump(frame)
        st.camera.zoom_by(3.0)                    # finer bricks come in under ``first``
        zoom._pump(frame)
        render_settings.set_setting(st, normals_from="membership")
        zoom._pump(frame)
        return frame.view3d_pixels().copy(), frame.refinement.cache.resident_levels()
    finally:
        frame.release()


def test_bricks_loaded_under_another_normal_source_get_stored_normals(gl_ctx, zarr_image):
    fresh, levels = _brick_cache_pixels(gl_ctx, zarr_image, "membership")
    assert levels.get(0, 0) > 0                   # level-0 bricks were loaded by the zoom
    for other in OTHERS:
        px, got = _brick_cache_pixels(gl_ctx, zarr_image, other)
        assert got == levels
        assert np.array_equal(px, fresh), other
