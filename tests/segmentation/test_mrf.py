"""The Potts / MRF refinement of phase 1.6 (segmentation.mrf): it lowers its energy, and it
cleans a noisy phantom better than the majority vote."""

import numpy as np
import pytest
from scipy import ndimage as ndi

from tagcast.segmentation import SegmentParams, segment
from tagcast.segmentation.mrf import potts_icm
from tagcast.segmentation.recombine import majority_vote


def _noisy_three_class(n=40, noise=0.55, seed=0):
    rng = np.random.default_rng(seed)
    g = np.ogrid[:n, :n, :n]
    truth = np.zeros((n, n, n), np.uint8)
    truth[(g[0] - n / 2) ** 2 + (g[1] - n / 2) ** 2 + (g[2] - n / 2) ** 2 < (0.4 * n) ** 2] = 1
    truth[(g[0] - n / 2) ** 2 + (g[1] - n / 2) ** 2 + (g[2] - n / 2) ** 2 < (0.2 * n) ** 2] = 2
    means = np.array([-0.8, 0.0, 0.8], np.float32)
    x = (means[truth] + rng.normal(0, noise, truth.shape)).astype(np.float32)
    nearest = np.argmin(np.abs(x[..., None] - means), axis=-1).astype(np.uint8)
    return x, truth, nearest


def test_icm_never_raises_the_energy():
    x, _, start = _noisy_three_class()
    _, info = potts_icm(x[..., None], start, k=3, beta=0.6, iterations=4, track_energy=True)
    e = info["energy"]
    assert len(e) >= 4
    for before, after in zip(e[0::2], e[1::2]):  # within a pass (same model): never up
        assert after <= before + 1e-6 * abs(before)
    assert e[-1] < 0.9 * e[0] or e[-1] < e[0] - 1000


def test_mrf_cleans_noise_better_than_the_vote():
    x, truth, start = _noisy_three_class()
    acc0 = np.mean(start == truth)
    voted = majority_vote(start, iterations=2)
    mrf, _ = potts_icm(x[..., None], start, k=3, beta=0.6, iterations=4)
    acc_vote, acc_mrf = np.mean(voted == truth), np.mean(mrf == truth)
    assert acc0 < 0.8  # the noise is real
    assert acc_mrf > acc_vote + 0.01, (acc0, acc_vote, acc_mrf)


def test_protected_and_invalid_voxels_stay():
    x, _, start = _noisy_three_class(n=20)
    start = start.copy()
    start[:2] = 255
    protect = np.zeros(start.shape, bool)
    protect[10, 10, :] = True
    out, _ = potts_icm(x[..., None], start, k=3, beta=2.0, iterations=3, invalid=255,
                       protect=protect)
    assert np.all(out[:2] == 255)
    np.testing.assert_array_equal(out[protect], start[protect])


def test_2d_and_bad_input():
    x, truth, start = _noisy_three_class(n=24)
    out, info = potts_icm(x[12][..., None], start[12], k=3, beta=0.6, iterations=3)
    assert out.shape == (24, 24) and np.mean(out == truth[12]) > np.mean(start[12] == truth[12])
    from tagcast.segmentation import SegmentationError
    with pytest.raises(SegmentationError, match="features shape"):
        potts_icm(x[..., None][:5], start, k=3)


def test_segment_with_the_mrf_option_reports_its_passes():
    x, truth, _ = _noisy_three_class(n=32, noise=0.35)
    res = segment(x, k=3, params=SegmentParams(spatial_prior="mrf", lowpass="none",
                                               modality="generic"))
    assert res.params.spatial_prior == "mrf" and res.report.vote_changes
    # ID 0 = darkest cluster; objects 1, 2 = the shell and the core
    core = res.labels[16, 16, 16]
    assert core != 0 and np.mean(res.labels[truth == 2] == core) > 0.9
    assert ndi.label(res.labels == core)[1] <= 3
