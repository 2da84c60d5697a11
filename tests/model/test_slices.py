"""Slice extraction in radiological orientation, aspect, window/level, overlay, crosshair, pick."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from tagcast.model import slices


def _marked(shape=(5, 6, 7)):
    """A volume whose voxel value encodes its index: v = 100·i + 10·j + k."""
    i, j, k = np.meshgrid(*[np.arange(n) for n in shape], indexing="ij")
    return 100 * i + 10 * j + k


@pytest.mark.parametrize("view, rows, cols", [("axial", 6, 5), ("coronal", 7, 5), ("sagittal", 7, 6)])
def test_slice_shapes(view, rows, cols):
    img = slices.extract(_marked(), view, 2)
    assert img.shape == (rows, cols) == slices.shape_of((5, 6, 7), view)


def test_axial_is_radiological_right_on_the_left_anterior_on_top():
    a = _marked()
    img = slices.extract(a, "axial", 3)
    # top-left pixel: most Right (i max) and most Anterior (j max); bottom-right: Left, Posterior
    assert img[0, 0] == a[4, 5, 3]
    assert img[-1, -1] == a[0, 0, 3]
    # moving right on screen goes towards the patient's left (i decreases)
    assert img[0, 1] == a[3, 5, 3]


def test_coronal_has_superior_on_top_and_right_on_the_left():
    a = _marked()
    img = slices.extract(a, "coronal", 2)
    assert img[0, 0] == a[4, 2, 6]          # Right, Superior
    assert img[-1, 0] == a[4, 2, 0]         # Right, Inferior


def test_sagittal_has_anterior_on_the_left_superior_on_top():
    a = _marked()
    img = slices.extract(a, "sagittal", 1)
    assert img[0, 0] == a[1, 5, 6]          # Anterior, Superior
    assert img[0, -1] == a[1, 0, 6]         # Posterior, Superior


def test_index_out_of_range_is_clamped():
    a = _marked()
    assert np.array_equal(slices.extract(a, "axial", 99), slices.extract(a, "axial", 6))


def test_aspect_follows_spacing():
    # 10 × 10 voxels in-plane but rows are 3 mm and columns 1 mm: three times taller than wide
    w, h = slices.fit_size((10, 20, 10), (1.0, 1.0, 3.0), "coronal", (300, 300))
    assert h == pytest.approx(300) and w == pytest.approx(100)
    assert slices.pixel_spacing((1.0, 2.0, 3.0), "sagittal") == (3.0, 2.0)


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(slices.VIEWS), st.integers(0, 4), st.integers(0, 5), st.integers(0, 6))
def test_pick_returns_the_voxel_drawn_at_that_pixel(view, i, j, k):
    a = _marked()
    shape = a.shape
    r, c = slices.voxel_to_slice(view, (i, j, k), shape)
    index = (i, j, k)[slices.FIXED_AXIS[view]]
    assert slices.extract(a, view, index)[r, c] == a[i, j, k]
    assert slices.slice_to_voxel(view, r, c, index, shape) == (i, j, k)


def test_window_level_maps_the_window_to_black_and_white():
    g = slices.window_level(np.array([-1000, -160, 40, 240, 3000]), 400, 40)
    assert g.tolist() == [0, 0, 128, 255, 255]


def test_overlay_colours_objects_and_leaves_hidden_ones_grey():
    grey = np.full((4, 4), 100, np.uint8)
    ids = np.zeros((4, 4), np.uint8)
    ids[:2, :2] = 1
    ids[2:, 2:] = 2
    table = np.array([[0, 0, 0, 0], [1, 0, 0, 1], [0, 0, 1, 0]], np.float32)  # 2 has alpha 0
    out = slices.overlay(grey, ids, table, alpha=1.0)
    assert out[0, 0].tolist() == [255, 0, 0, 255]
    assert out[3, 3].tolist() == [100, 100, 100, 255]
    assert out[0, 3].tolist() == [100, 100, 100, 255]
    half = slices.overlay(grey, ids, table, alpha=0.5)
    assert half[0, 0, :3].tolist() == [178, 50, 50]


def test_outline_mode_draws_only_the_border():
    grey = np.zeros((7, 7), np.uint8)
    ids = np.zeros((7, 7), np.uint8)
    ids[1:6, 1:6] = 1
    table = np.array([[0, 0, 0, 0], [0, 1, 0, 1]], np.float32)
    out = slices.overlay(grey, ids, table, alpha=0.5, outline=True)
    assert out[3, 3, 1] == 0               # inside: untouched
    assert out[1, 3, 1] == 255             # border: drawn
    assert out[0, 3, 1] == 0               # background stays


def test_crosshair_passes_through_the_cursor_voxel():
    a = _marked()
    img = slices.compose(a, None, None, "axial", (1, 2, 3), window=1000, level=300)
    r, c = slices.voxel_to_slice("axial", (1, 2, 3), a.shape)
    assert tuple(img[0, c, :3]) == slices.VIEW_COLOURS["sagittal"]   # vertical line = plane i
    assert tuple(img[r, 0, :3]) == slices.VIEW_COLOURS["coronal"]    # horizontal line = plane j
    plain = slices.compose(a, None, None, "axial", (1, 2, 3), window=1000, level=300, crosshair=False)
    assert np.array_equal(plain[..., 0], plain[..., 1])              # grey only


def test_pick_gives_file_label_values():
    ids = np.zeros((4, 4, 4), np.uint8)
    ids[3, 3, 0] = 1
    values = np.array([0, 70000])
    r, c = slices.voxel_to_slice("axial", (3, 3, 0), ids.shape)
    assert slices.pick(ids, values, "axial", 0, r, c) == ((3, 3, 0), 70000)
    assert slices.pick(ids, values, "axial", 0, 3, 3)[1] is None
