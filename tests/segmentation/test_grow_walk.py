"""``"adaptive-walk"``: the adaptive flood, its boundary band re-decided by a random walk where
three or more objects are seeded (segmentation/grow_walk.py)."""

import numpy as np
import pytest
from scipy import ndimage as ndi
from scipy.sparse import lil_matrix
from scipy.sparse.linalg import spsolve
from tagcast.segmentation import GROW_METHODS, SeedGrower, grow_from_seeds
from tagcast.segmentation import grow_walk as gw
from tagcast.segmentation.grow import DEFAULT_METHOD

BG = 9


def _voronoi(seed=0, n=14, k=3):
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
    band = gw.boundary_band(labels, width) & ~fixed & (labels >= 0)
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
def test_the_band_walk_equals_a_direct_solve(seed, width, scale):
    labels, fixed, intensity = _voronoi(seed)
    got = gw.refine_band(labels, fixed, intensity, width=width, scale=scale, tol=1e-10,
                         maxiter=5000)
    want = _reference(labels, fixed, intensity, width, scale)
    assert np.count_nonzero(got != labels) > 0          # the walk moved some voxels
    np.testing.assert_array_equal(got, want)


def test_fixed_unlabelled_and_far_voxels_keep_their_label():
    labels, fixed, intensity = _voronoi(3)
    labels[:3] = -1                                      # unlabelled slab
    got = gw.refine_band(labels, fixed, intensity, width=2, scale=1.5)
    band = gw.boundary_band(labels, 2) & ~fixed & (labels >= 0)
    np.testing.assert_array_equal(got[~band], labels[~band])
    assert np.count_nonzero(got[band] != labels[band]) > 0
    assert (got[labels >= 0] >= 0).all()


def test_a_flood_boundary_off_the_edge_moves_to_the_edge():
    """The claim on a small case: where the flood put a boundary beside the intensity step
    (two voxels off), the walk puts it on the step."""
    lab = np.zeros((3, 3, 12), np.int32)
    lab[..., 6:] = 1                                     # the flood's boundary at 6
    lab[:, 1, 2] = 2                                     # a third label, far from it
    img = np.zeros(lab.shape, np.float32)
    img[..., 8:] = 20.0                                  # the edge is at 8
    fixed = np.zeros(lab.shape, bool)
    fixed[..., 0] = fixed[..., -1] = True
    got = gw.refine_band(lab, fixed, img, width=2, scale=1.5)
    assert (got[..., 6:8] == 0).all() and (got[..., 8:] == 1).all()


def _scene(seed=5, k=4):
    """Touching cells of equal mean (no intensity border between them) in a dim body, seeds
    for ``k`` of them and background dots."""
    rng = np.random.default_rng(seed)
    labels, _, _ = _voronoi(seed, n=22, k=k)
    img = 50.0 + rng.normal(0, 6.0, labels.shape)
    img[:, :, :2] = 10.0                                 # a background slab
    seeds = np.zeros(labels.shape, np.int16)
    for v in range(k):
        at = np.argwhere(ndi.binary_erosion(labels == v, iterations=2))
        seeds[tuple(at[:: max(len(at) // 5, 1)].T)] = v + 1
    seeds[::4, ::4, 0] = BG
    return img.astype(np.float32), seeds


def test_listed_and_the_default():
    assert "adaptive-walk" in GROW_METHODS and DEFAULT_METHOD == "adaptive-walk"
    assert gw.walks([1, 2, 3, BG], BG) and gw.walks([1, 2, 3], None)
    assert not gw.walks([1, 2, BG], BG) and not gw.walks([1, BG], BG)


def test_seed_voxels_never_change_label_and_the_grow_repeats():
    img, seeds = _scene()
    first = grow_from_seeds(img, seeds, background=BG, method="adaptive-walk")
    again = SeedGrower(img, method="adaptive-walk").grow(seeds, background=BG)
    np.testing.assert_array_equal(first, again)
    obj = (seeds != 0) & (seeds != BG)
    np.testing.assert_array_equal(first[obj], seeds[obj])
    assert (first[seeds == BG] == 0).all()
    plain = grow_from_seeds(img, seeds, background=BG, method="adaptive")
    changed = first != plain
    assert changed.any()                                 # the walk moved voxels…
    band = gw.boundary_band(plain, gw.WIDTH)
    assert not (changed & ~band).any()                   # …only on the flood's boundary band


def test_fewer_than_three_objects_grow_as_adaptive_voxel_for_voxel():
    img, seeds = _scene()
    seeds[(seeds == 3) | (seeds == 4)] = 0
    walk = grow_from_seeds(img, seeds, background=BG, method="adaptive-walk")
    np.testing.assert_array_equal(walk, grow_from_seeds(img, seeds, background=BG, method="adaptive"))


def test_a_continued_front_is_the_continued_flood_walked_and_a_reset_is_a_fresh_grow():
    img, seeds = _scene()
    more = seeds.copy()
    labels, _, _ = _voronoi(5, n=22, k=4)
    at = np.argwhere((labels == 1) & (seeds == 0))[:2]   # a small stroke inside object 2
    more[tuple(at.T)] = 2
    walk, flood = SeedGrower(img, method="adaptive-walk"), SeedGrower(img)
    walk.grow(seeds, background=BG)
    flood.grow(seeds, background=BG)
    cont, plain = walk.grow(more, background=BG), flood.grow(more, background=BG)
    assert walk.last_was_incremental and flood.last_was_incremental
    changed = cont != plain
    assert not (changed & ~gw.boundary_band(plain, gw.WIDTH)).any()
    np.testing.assert_array_equal(cont[more == 2], 2)
    walk.reset_front()
    fresh = SeedGrower(img, method="adaptive-walk").grow(more, background=BG)
    np.testing.assert_array_equal(walk.grow(more, background=BG), fresh)


def test_through_the_api_and_the_cli(tmp_path):
    import nibabel as nib
    import tagcast
    from tagcast.cli.main import main
    img, seeds = _scene()
    got = tagcast.grow(img, seeds, background=BG, method="adaptive-walk")
    np.testing.assert_array_equal(got, grow_from_seeds(img, seeds, background=BG,
                                                       method="adaptive-walk"))
    for name, arr in (("img", img), ("seeds", seeds)):
        nib.save(nib.Nifti1Image(arr, np.eye(4)), str(tmp_path / f"{name}.nii.gz"))
    out = tmp_path / "out.nii.gz"
    assert main(["grow", str(tmp_path / "img.nii.gz"), "--seeds", str(tmp_path / "seeds.nii.gz"),
                 "-o", str(out), "--background", str(BG), "--method", "adaptive-walk"]) == 0
    np.testing.assert_array_equal(np.asarray(nib.load(str(out)).dataobj), got)


def test_an_isolated_unknown_does_not_cost_its_label_the_band():
    """A band voxel whose six neighbours are all unlabelled (an accepted object's locked voxels
    around it) has no edge: it must keep its label and leave its label's walk as it is.  Until
    session 12 its preconditioner step was r / 0, the label's whole system became nan, the vote
    never picks nan, and the label lost every band voxel — the viewer's re-grown spleen and
    kidney doubled beside an accepted liver (docs/walk-session12.md, defect 1)."""
    lab = np.zeros((7, 7, 24), np.int32)
    lab[..., 12:] = 1                                   # the flood's boundary at 12
    img = np.zeros(lab.shape, np.float32)
    img[..., 16:] = 50.0                                # the image's edge at 16
    fixed = np.zeros(lab.shape, bool)
    fixed[..., 0] = fixed[..., -1] = True
    plain = gw.refine_band(lab, fixed, img, width=5, scale=2.0)
    isolated = lab.copy()
    for axis in range(3):
        for step in (-1, 1):
            at = [3, 3, 6]
            at[axis] += step
            isolated[tuple(at)] = -1                    # unlabelled all round (3, 3, 6)
    out = gw.refine_band(isolated, fixed, img, width=5, scale=2.0)
    assert plain[0, 0].tolist() == [0] * 16 + [1] * 8   # the walk moves the boundary to the edge
    assert out[0, 0].tolist() == plain[0, 0].tolist()   # label 0 keeps its band there too
    assert out[3, 3, 6] == 0                            # the isolated voxel keeps its label
