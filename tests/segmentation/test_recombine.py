"""Phase 1.6a: majority vote (Fig. 11), edge protection, 2D (8) and 3D (26) neighbourhoods."""

import numpy as np
import pytest

from tagcast.segmentation import SegmentationError
from tagcast.segmentation.recombine import majority_vote

FIG11 = np.array([[4, 4, 2], [4, 1, 4], [3, 4, 4]], np.uint8)


def test_fig11_centre_becomes_4():
    out = majority_vote(FIG11)
    assert out[1, 1] == 4
    assert FIG11[1, 1] == 1  # the input is not modified


def test_fig11_edge_pixel_is_left_alone():
    edges = np.zeros((3, 3), bool)
    edges[1, 1] = True
    assert majority_vote(FIG11, edges=edges)[1, 1] == 1


@pytest.mark.parametrize("ndim", [2, 3])
def test_isolated_voxel_removed_in_nd(ndim):
    lab = np.full((5,) * ndim, 2, np.uint8)
    lab[(2,) * ndim] = 7
    out = majority_vote(lab)
    assert np.all(out == 2)


def test_3d_uses_26_neighbours():
    # the centre's 6 face neighbours are 1, the 20 others 2: with 26 neighbours 2 wins
    lab = np.full((3, 3, 3), 2, np.uint8)
    for off in [(0, 1, 1), (2, 1, 1), (1, 0, 1), (1, 2, 1), (1, 1, 0), (1, 1, 2)]:
        lab[off] = 1
    lab[1, 1, 1] = 1
    assert majority_vote(lab)[1, 1, 1] == 2


def test_invalid_voxels_neither_vote_nor_change():
    lab = np.full((5, 5), 255, np.uint8)
    lab[2, 2] = 1
    lab[2, 3] = 0
    out = majority_vote(lab, invalid=255)
    assert out[0, 0] == 255 and out[2, 2] in (0, 1)


def test_uint16_labels():
    lab = np.full((4, 4), 300, np.uint16)
    lab[1, 1] = 1000
    out = majority_vote(lab)
    assert out.dtype == np.uint16 and np.all(out == 300)


def test_shape_mismatch_is_an_error():
    with pytest.raises(SegmentationError, match=r"\(2, 2\).*\(3, 3\)"):
        majority_vote(FIG11, edges=np.zeros((2, 2), bool))


def test_gate_needs_feature_evidence():
    # a one-pixel-wide bright line (label 1) in a dark field (label 0): the plain vote erases
    # it; with the gate its pixels stay, since they lie far from the dark centre
    lab = np.zeros((7, 7), np.uint8)
    lab[:, 3] = 1
    feats = np.where(lab == 1, 1.0, 0.0)[..., None].astype(np.float32)
    feats[:, 3] -= 0.05
    centres = np.array([[0.0], [1.0]])
    assert not majority_vote(lab).any()
    gated = majority_vote(lab, features=feats, centres=centres, gate=3.0)
    np.testing.assert_array_equal(gated, lab)
    with pytest.raises(SegmentationError, match="features and centres"):
        majority_vote(lab, gate=2.0)
