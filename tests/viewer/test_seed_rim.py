"""Seeds in a slice are drawn with a dark one-pixel rim outside them.  Background seeds are
white: on a bright MR's skin (217-231 grey two voxels away) a white dab with no rim could not
be told from the skin (WALK8, docs/walk-session11.md)."""

import numpy as np
from tagcast.model import slices
from tagcast.viewer.actions import slices as slices_actions
from tagcast.viewer.editor import seeds
from tagcast.viewer.editor import state as es

from tests.viewer.test_editor import _seed, state  # noqa: F401


def test_a_background_seed_on_bright_tissue_has_a_dark_rim(state):  # noqa: F811
    state.cursor = np.array([24, 24, 44])
    _seed(state, es.BACKGROUND_SEED, (24, 24, 44))
    bright = np.full_like(slices_actions.slice_image(state, "axial"), 230)
    img = seeds.decorate_slice(state, "axial", bright.copy())
    r, c = slices.voxel_to_slice("axial", (24, 24, 44), state.labels.ids.shape)
    painted = (img[..., :3] == 255).all(axis=-1)
    assert painted[r, c]                                   # the seed itself: white
    ring = np.zeros_like(painted)                          # 8-neighbours of the seed
    padded = np.pad(painted, 1)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            ring |= padded[1 + dr:1 + dr + painted.shape[0], 1 + dc:1 + dc + painted.shape[1]]
    ring &= ~painted
    rows, cols = np.nonzero(painted)
    assert ring.any() and (img[ring, :3] == 0).all()       # every pixel round it: black
    far = np.ones_like(painted)
    far[rows.min() - 2:rows.max() + 3, cols.min() - 2:cols.max() + 3] = False
    assert (img[far, :3] == 230).all()                     # the rest of the picture untouched
