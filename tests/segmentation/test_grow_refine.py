"""The random-walker refinement of the grow's boundary band (segmentation/grow_refine.py)."""

import numpy as np
import pytest
from scipy import ndimage as ndi
from scipy.sparse import lil_matrix
from scipy.sparse.linalg import spsolve

from tagcast.segmentation import SeedGrower
from tagcast.segmentation import grow as grow_mod
from tagcast.segmentation import grow_refine as gr


def _case(seed=0, n=14, k=3):
    rng = np.random.default_rng(seed)
    centres = rng.uniform(0, n, (k, 3))
    grid = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), -1)
    labels = np.argmin(((grid[..., None, :] - centres) ** 2).sum(-1), -1).astype(np.int32)
    intensity = (rng.normal(0, 1, labels.shape) + 3.0 * np.roll(labels, 2, axis=1)).astype(
        np.float32)
    fixed = rng.random(labels.shape) < 0.05
    return labels, fixed, intensity


def _reference(labels, fixed, intensity, width, scale):
    """The same walk written out voxel by voxel: per label a direct solve on the band voxels
    within width + 1 of it, every other voxel a boundary value; the highest probability wins."""
    band = gr.boundary_band(labels, width) & ~fixed & (labels >= 0)
    best_p = np.full(labels.shape, -1.0)
    out = labels.copy()
    steps = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
    for value in range(labels.max() + 1):
        near = ndi.binary_dilation(labels == value, np.ones((3, 3, 3), bool),
                                   iterations=width + 1)
        unknown = [tuple(p) for p in np.argwhere(band & near)]
        if not unknown:
            continue
        index = {p: i for i, p in enumerate(unknown)}
        mat = lil_matrix((len(unknown), len(unknown)))
        rhs = np.zeros(len(unknown))
        for p, i in index.items():
            for s in steps:
                q = tuple(np.add(p, s))
                if min(q) < 0 or any(c >= n for c, n in zip(q, labels.shape)) or labels[q] < 0:
                    continue
                w = np.exp(-((float(intensity[p]) - float(intensity[q])) / scale) ** 2) + 1e-6
                mat[i, i] += w
                if q in index:
                    mat[i, index[q]] -= w
                elif labels[q] == value:
                    rhs[i] += w
        prob = spsolve(mat.tocsc(), rhs)
        for p, i in index.items():
            if prob[i] > best_p[p]:
                best_p[p], out[p] = prob[i], value
    return out


@pytest.mark.parametrize("seed,width,scale", [(0, 1, 1.5), (1, 1, 3.0), (2, 2, 1.5)])
def test_refine_equals_a_direct_solve(seed, width, scale):
    labels, fixed, intensity = _case(seed)
    got = gr.refine_band(labels, fixed, intensity, width=width, scale=scale, tol=1e-10,
                         maxiter=5000)
    want = _reference(labels, fixed, intensity, width, scale)
    assert np.count_nonzero(got != labels) > 0          # the walk moved some voxels
    np.testing.assert_array_equal(got, want)


def test_fixed_unlabelled_and_far_voxels_keep_their_label():
    labels, fixed, intensity = _case(3)
    labels[:3] = -1                                      # unlabelled slab
    got = gr.refine_band(labels, fixed, intensity, width=1, scale=1.5)
    band = gr.boundary_band(labels, 1) & ~fixed & (labels >= 0)
    np.testing.assert_array_equal(got[~band], labels[~band])
    assert np.count_nonzero(got[band] != labels[band]) > 0
    assert (got[labels >= 0] >= 0).all()


def test_grow_with_the_refinement_keeps_seeds_and_is_repeatable(monkeypatch):
    labels, _, intensity = _case(4, n=20, k=4)
    seeds = np.zeros(labels.shape, np.int16)
    for v in range(4):
        at = np.argwhere(ndi.binary_erosion(labels == v, iterations=2))
        seeds[tuple(at[:: max(len(at) // 6, 1)].T)] = v + 1
    monkeypatch.setattr(grow_mod, "REFINE_WIDTH", 1)
    first = SeedGrower(intensity, method="adaptive").grow(seeds)
    again = SeedGrower(intensity, method="adaptive").grow(seeds)
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(first[seeds != 0], seeds[seeds != 0])
    monkeypatch.setattr(grow_mod, "REFINE_WIDTH", 0)
    plain = SeedGrower(intensity, method="adaptive").grow(seeds)
    assert np.count_nonzero(plain != first) > 0          # the refinement changed the result
