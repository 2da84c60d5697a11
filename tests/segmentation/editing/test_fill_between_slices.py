"""Fill between slices: a sphere drawn on every 5th slice comes back, next to ITK's
MorphologicalContourInterpolator (Slicer's Fill between slices) run on the same slices."""

import subprocess
import sys

import numpy as np
import pytest
from tagcast.segmentation.editing import EditingError, fill_between_slices


def _dice(a, b):
    return 2.0 * (a & b).sum() / (a.sum() + b.sum())


def _sphere(n=48, r=16.0, centre=(23.3, 24.1, 22.7)):
    z, y, x = np.mgrid[:n, :n, :n]
    return ((z - centre[0]) ** 2 + (y - centre[1]) ** 2 + (x - centre[2]) ** 2) <= r * r


def _every(truth, step, axis, value=1):
    lab = np.zeros(truth.shape, np.uint8)
    sl = [slice(None)] * 3
    sl[axis] = slice(0, None, step)
    lab[tuple(sl)][truth[tuple(sl)]] = value
    return lab


_ITK = """
import os, sys, numpy as np
try:
    import itk
except ImportError:
    sys.exit(3)
lab = np.load(sys.argv[1])
out = itk.morphological_contour_interpolator(itk.image_from_array(lab), axis=int(sys.argv[3]))
np.save(sys.argv[2], itk.array_from_image(out))
os._exit(0)   # ITK 5.4 can abort while the interpreter shuts down; the result is saved
"""


def _itk(lab, axis, tmp_path):
    """ITK's interpolation of ``lab`` along numpy ``axis`` (in a child process: see _ITK)."""
    np.save(tmp_path / "in.npy", lab)
    res = subprocess.run([sys.executable, "-c", _ITK, str(tmp_path / "in.npy"), str(tmp_path / "out.npy"),
                          str(2 - axis)], capture_output=True, timeout=300)
    if res.returncode == 3:
        pytest.skip("itk-morphologicalcontourinterpolation is not installed (pip install 'tagcast[bench]')")
    assert res.returncode == 0, res.stderr.decode()[-500:]
    return np.load(tmp_path / "out.npy")


@pytest.mark.parametrize("axis", [0])
def test_sphere_every_5th_slice_against_itk(tmp_path, axis):
    truth = _sphere()
    lab = _every(truth, 5, axis)
    ours = fill_between_slices(lab, axis=axis) == 1
    ref = _itk(lab, axis, tmp_path) == 1
    d_ours, d_itk = _dice(ours, truth), _dice(ref, truth)
    assert d_ours >= 0.95, d_ours
    assert d_ours >= d_itk - 0.01, (d_ours, d_itk)   # measured: 0.959 vs ITK 0.950, agreement 0.980
    assert _dice(ours, ref) >= 0.95
    assert np.array_equal(fill_between_slices(lab) == 1, ours)   # the axis found by itself
    drawn = [slice(None)] * 3
    drawn[axis] = slice(0, None, 5)
    assert np.array_equal(ours[tuple(drawn)], lab[tuple(drawn)] == 1)   # drawn slices kept


def test_two_objects_each_filled_and_others_untouched():
    a = _sphere(40, 9.0, (19.5, 12.0, 12.0))
    b = _sphere(40, 8.0, (19.5, 27.0, 27.0))
    lab = _every(a, 4, 0, 2) + _every(b, 4, 0, 6)
    lab[3, 0:3, 0:3] = 9                   # an object drawn on one slice only: no gaps
    out = fill_between_slices(lab)
    assert _dice(out == 2, a) > 0.9 and _dice(out == 6, b) > 0.9
    assert np.array_equal(out == 9, lab == 9)
    only6 = fill_between_slices(lab, values=6)
    assert np.array_equal(only6 == 2, lab == 2) and _dice(only6 == 6, b) > 0.9


def test_filled_voxels_do_not_replace_other_objects_unless_asked():
    lab = np.zeros((5, 8, 8), np.uint8)
    lab[0, 2:6, 2:6] = 1
    lab[4, 2:6, 2:6] = 1
    lab[2, 3, 3] = 4
    assert fill_between_slices(lab, values=1)[2, 3, 3] == 4
    assert fill_between_slices(lab, values=1, overwrite=True)[2, 3, 3] == 1
    assert (fill_between_slices(lab, values=1)[1:4, 2:6, 2:6] != 0).all()


def test_a_region_that_moves_sideways_is_followed():
    lab = np.zeros((9, 30, 30), np.uint8)
    lab[0, 4:10, 4:10] = 1
    lab[8, 18:24, 18:24] = 1                # no overlap: aligned on the centroids
    out = fill_between_slices(lab, axis=0)
    for z in range(9):
        ys, xs = np.nonzero(out[z] == 1)
        assert len(ys) == 36
        assert abs(ys.mean() - (6.5 + 14 * z / 8)) <= 1.0 and abs(xs.mean() - (6.5 + 14 * z / 8)) <= 1.0


def test_branching_region_is_interpolated_as_one_group():
    lab = np.zeros((7, 20, 30), np.uint8)
    lab[0, 5:15, 5:25] = 3                  # one wide region
    lab[6, 5:15, 5:12] = 3                  # splits into two
    lab[6, 5:15, 18:25] = 3
    out = fill_between_slices(lab)
    sizes = [(out[z] == 3).sum() for z in range(7)]
    assert sizes[0] > sizes[3] > sizes[6] and all(s > 0 for s in sizes)


def test_2d_labels_rows_as_slices():
    lab = np.zeros((5, 10), np.uint8)
    lab[0, 2:8] = 1
    lab[4, 3:7] = 1
    out = fill_between_slices(lab, axis=0)
    assert all((out[r] == 1).sum() >= 4 for r in range(5))


def test_bad_arguments():
    lab = np.zeros((4, 4, 4), np.uint8)
    lab[0, 1, 1] = lab[3, 1, 1] = 1
    with pytest.raises(EditingError, match="axis must be 0 … 2"):
        fill_between_slices(lab, axis=3)
    with pytest.raises(EditingError, match="does not occur"):
        fill_between_slices(lab, values=[1, 2])
    with pytest.raises(EditingError, match="integer"):
        fill_between_slices(lab, values="1")


@pytest.mark.parametrize("axis", [1, 2])
def test_sphere_every_5th_slice_along_other_axes(axis):
    truth = _sphere()
    assert _dice(fill_between_slices(_every(truth, 5, axis)) == 1, truth) >= 0.95


# measured by `python3 -m benchmarks.label_tools_bench --fill-quality` (64³, every 5th axial
# slice): ours 0.971 / 0.995 / 0.980 / 0.972, ITK's MorphologicalContourInterpolator on the
# same slices 0.962 / 0.989 / 0.979 / 0.955
@pytest.mark.parametrize("name", ["torus", "twisted C", "merging", "tilted"])
def test_shapes_that_split_turn_merge_and_move(name):
    from benchmarks.label_tools_bench import drawn_every, fill_shapes

    lab, truth = drawn_every(fill_shapes()[name])
    assert _dice(fill_between_slices(lab, axis=0) == 1, truth) >= 0.95
