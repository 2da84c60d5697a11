"""The neck split of phase 1.6 (segmentation.necks): touching objects of one class come apart."""

import numpy as np

from tagcast.segmentation import SegmentParams, segment
from tagcast.segmentation.necks import inner_background, split_necks


def _two_touching_balls(n=48, r=10, gap=17):
    g = np.ogrid[:n, :28, :28]
    a = (g[0] - 12) ** 2 + (g[1] - 14) ** 2 + (g[2] - 14) ** 2 <= r * r
    b = (g[0] - 12 - gap) ** 2 + (g[1] - 14) ** 2 + (g[2] - 14) ** 2 <= r * r
    return a, b


def test_two_touching_balls_become_two_objects():
    a, b = _two_touching_balls()
    assert np.any(a & b)  # they overlap: one connected object
    lab = (a | b).astype(np.uint8)
    new, source, created = split_necks(lab, spacing=(1, 1, 1), depth_mm=2.0)
    assert created == 1 and source.tolist() == [0, 1, 1]
    ia, ib = np.bincount(new[a & ~b]).argmax(), np.bincount(new[b & ~a]).argmax()
    assert ia != ib and ia > 0 and ib > 0
    assert np.mean(new[a & ~b] == ia) > 0.95 and np.mean(new[b & ~a] == ib) > 0.95


def test_a_plain_ellipsoid_stays_whole():
    g = np.ogrid[:40, :30, :30]
    ell = ((g[0] - 20) / 16.0) ** 2 + ((g[1] - 15) / 10.0) ** 2 + ((g[2] - 15) / 10.0) ** 2 <= 1
    new, _, created = split_necks(ell.astype(np.uint8), spacing=(1, 1, 1), depth_mm=2.0)
    assert created == 0 and np.array_equal(new > 0, ell)


def test_segment_splits_necks_when_asked():
    a, b = _two_touching_balls()
    rng = np.random.default_rng(0)
    img = np.where(a | b, 150.0, 20.0).astype(np.float32) + rng.normal(0, 5, a.shape).astype(np.float32)
    base = SegmentParams(modality="generic")
    whole = segment(img, k=2, params=base)
    cut = segment(img, k=2, params=base.replace(necks=True, neck_depth_mm=2.0))
    assert len(whole.objects) == 1 and len(cut.objects) == 2
    assert cut.report.neck_split_created == 1
    assert {o.cluster for o in cut.objects} == {1}


def test_inner_background_keeps_the_outer_air():
    lab = np.zeros((20, 20, 20), np.uint8)
    lab[3:17, 3:17, :] = 1          # a body through every slice
    lab[6:10, 6:10, 5:15] = 0       # an enclosed hole: inner
    lab[11:15, 11:15, 12:] = 0      # a hole open to the top face only (a cut lung): inner
    inner = inner_background(lab, 0, min_voxels=5)
    assert inner[8, 8, 10] and inner[13, 13, 19]
    assert not inner[0, 0, 0] and inner.sum() == 4 * 4 * 10 + 4 * 4 * 8
