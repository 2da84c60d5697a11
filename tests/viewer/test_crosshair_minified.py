"""The slice crosshair stays on screen when a slice picture is drawn smaller than its voxels
(WALK, session 3): a coronal view of a 400-plane volume in a ~150-pixel-high cell samples only
some texel rows (NEAREST), and the one-texel line of the axial plane vanished on the rows it
skipped — in the brick-cache view of the 4 GB OME-Zarr the axial line was missing from the
coronal and sagittal views at the opening plane.  The line is now as many texels wide as a
screen pixel covers."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest

from tagcast.model import slices

SHAPE = (40, 40, 400)          # x, y, z: the coronal picture has 400 rows


@pytest.fixture
def tall_scene():
    from tagcast.model.labels import labels_from_array
    from tagcast.model.lut import LookupTable
    from tagcast.model.volume import Volume

    data = np.zeros(SHAPE, np.int16)
    data[::2] = 100                              # some texture, never the crosshair's colours
    aff = np.eye(4)
    lab = labels_from_array(np.zeros(SHAPE, np.uint8), affine=aff, spacing=(1.0, 1.0, 1.0))
    return Volume(data, (1.0, 1.0, 1.0), aff), lab, LookupTable.for_values(lab.values, {})


def _line_rows(rgb, rect, colour):
    """Screen rows inside ``rect`` where most pixels have ``colour`` (a horizontal line)."""
    x0, y0, x1, y1 = int(rect.x) + 1, int(rect.y) + 1, int(rect.x + rect.w) - 1, int(rect.y + rect.h) - 1
    part = rgb[y0:y1, x0:x1, :3].astype(int)
    hit = (np.abs(part - np.array(colour)).sum(axis=2) < 30).mean(axis=1) > 0.8
    return np.nonzero(hit)[0] + y0


def test_the_axial_line_shows_in_a_minified_coronal_view_at_every_plane(make_ui, tall_scene):
    ui = make_ui((800, 500), scene=tall_scene, shading=False)
    rect = ui.frame_ui.slice_rects["coronal"]
    assert rect.h < SHAPE[2] / 2                  # minified: fewer screen rows than texel rows
    missing = []
    for z in range(150, 170):                     # consecutive planes: some rows are skipped
        ui.state.cursor[:] = (20, 20, z)
        rgb = ui.frame()
        rows = _line_rows(rgb, ui.frame_ui.slice_rects["coronal"], slices.VIEW_COLOURS["axial"])
        if len(rows) == 0:
            missing.append(z)
        else:                                     # where the plane is: within two screen rows
            want = rect.y + (SHAPE[2] - 1 - z + 0.5) / SHAPE[2] * rect.h
            assert abs(rows.mean() - want) <= 2.0, (z, rows, want)
    assert missing == [], f"no axial line in the coronal view at z = {missing}"


def test_crosshair_thickness_is_the_texels_a_pixel_covers():
    assert slices.crosshair_thickness((400, 40), (200.0, 150.0)) == (3, 1)
    assert slices.crosshair_thickness((100, 100), (300.0, 300.0)) == (1, 1)   # magnified
    assert slices.crosshair_thickness((512, 512), (256.0, 256.0)) == (2, 2)
    rgba = np.zeros((10, 10, 4), np.uint8)
    slices.draw_crosshair(rgba, "axial", (4, 4, 0), (10, 10, 1), thickness=(3, 2))
    rows = np.nonzero((rgba[:, 0, :3] == slices.VIEW_COLOURS["coronal"]).all(axis=1))[0]
    cols = np.nonzero((rgba[0, :, :3] == slices.VIEW_COLOURS["sagittal"]).all(axis=1))[0]
    assert rows.tolist() == [4, 5, 6] and cols.tolist() == [5, 6]   # centred on row 5, col 5
