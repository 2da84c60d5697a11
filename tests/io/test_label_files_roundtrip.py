"""Property tests: any labels on any (oblique, flipped) grid survive .seg.nrrd, MetaImage and mask
folders — same file values, same world position of every voxel — and Slicer's reader agrees."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import slicerio
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from tagcast.io import load_labels, write_labels
from tagcast.model.labels import labels_from_array

_SETTINGS = settings(max_examples=25, deadline=None)


@st.composite
def grids(draw):
    """A 4×4 affine: a rotation about a random axis, axis flips, spacings and an origin."""
    angle = draw(st.floats(-0.6, 0.6))
    axis = np.array([draw(st.floats(-1, 1)) for _ in range(3)]) + [0, 0, 1e-3]
    axis /= np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    rot = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
    flips = np.array([draw(st.sampled_from([-1.0, 1.0])) for _ in range(3)])
    spacing = np.array([draw(st.floats(0.3, 4.0)) for _ in range(3)])
    aff = np.eye(4)
    aff[:3, :3] = rot * (flips * spacing)[None, :]
    aff[:3, 3] = [draw(st.floats(-300, 300)) for _ in range(3)]
    return aff


@st.composite
def label_arrays(draw):
    shape = tuple(draw(st.integers(1, 6)) for _ in range(3))
    values = draw(st.lists(st.integers(1, 70000), min_size=1, max_size=5, unique=True))
    seed = draw(st.integers(0, 2**16))
    rng = np.random.default_rng(seed)
    arr = rng.choice([0] + values, size=shape)
    return arr.astype(np.uint32 if max(values) > 65535 else np.uint16)


def _world(labels) -> dict[int, np.ndarray]:
    """World (RAS mm) position of every labelled voxel, grouped by file value, sorted."""
    out = {}
    data = labels.original()
    for v in np.unique(data[data != 0]).tolist():
        idx = np.argwhere(data == v)
        pts = (labels.affine @ np.c_[idx, np.ones(len(idx))].T)[:3].T
        key = np.round(pts, 6) + 0.0  # sort on rounded positions (1e-191 vs 0 must tie; -0 → 0)
        out[v] = pts[np.lexsort(key.T[::-1])]
    return out


def _same_world(a, b) -> None:
    """Every labelled voxel of ``a`` has one of ``b`` at the same place (1e-6 mm + 1e-7 of the
    coordinate: a float32 file affine), value for value, one to one.

    Matched as nearest neighbours, not by sorting the points: two float32 copies of one point
    can round to either side of a 6th decimal, and the sort then pairs different voxels (found
    by hypothesis: y = -0.6122555 vs -0.6122554 put two points of a mask folder apart)."""
    from scipy.spatial import cKDTree

    wa, wb = _world(a), _world(b)
    assert sorted(wa) == sorted(wb)
    for v in wa:
        assert len(wa[v]) == len(wb[v]), v
        _, idx = cKDTree(wb[v]).query(wa[v])
        assert len(set(idx.tolist())) == len(idx), v
        np.testing.assert_allclose(wa[v], wb[v][idx], atol=1e-6)   # (and rtol 1e-7) as before


@_SETTINGS
@given(arr=label_arrays(), affine=grids(), fmt=st.sampled_from(["seg.nrrd", "mha", "mhd"]))
def test_labels_keep_values_and_world_positions(arr, affine, fmt):
    labels = labels_from_array(arr, affine=affine, spacing=(1, 1, 1))
    with tempfile.TemporaryDirectory() as tmp:
        back = load_labels(write_labels(labels, Path(tmp) / f"l.{fmt}"))
    _same_world(labels, back)


@_SETTINGS
@given(arr=label_arrays(), affine=grids())
def test_slicer_reads_the_same_voxels_at_the_same_lps_positions(arr, affine):
    labels = labels_from_array(arr, affine=affine, spacing=(1, 1, 1))
    with tempfile.TemporaryDirectory() as tmp:
        seg = slicerio.read_segmentation(str(write_labels(labels, Path(tmp) / "l.seg.nrrd")))
    ijk_to_ras = np.diag([-1.0, -1.0, 1.0, 1.0]) @ seg["ijkToLPS"]
    from_slicer = labels_from_array(seg["voxels"], affine=ijk_to_ras, spacing=(1, 1, 1))
    _same_world(labels, from_slicer)
    assert sorted(s["labelValue"] for s in seg["segments"]) == labels.values[1:].tolist()


@settings(max_examples=10, deadline=None)
@given(arr=label_arrays(), affine=grids())
def test_mask_folder_round_trip(arr, affine):
    labels = labels_from_array(arr, affine=affine, spacing=(1, 1, 1))
    assume(labels.n_ids >= 2)   # no objects: refused (test_mask_folder.py)
    with tempfile.TemporaryDirectory() as tmp:
        back = load_labels(write_labels(labels, tmp + "/masks/"))
    # mask folders number objects 1…N by name; names "label_<v>" sort as strings, so compare
    # the objects by their name
    names = {e.name: v for v, e in back.metadata["lut"].entries.items()}
    remap = {names[f"label_{v}"]: v for v in labels.values[1:].tolist()}
    data = back.original()
    restored = np.zeros_like(data, dtype=np.int64)
    for new, old in remap.items():
        restored[data == new] = old
    restored_labels = labels_from_array(restored, affine=back.affine, spacing=(1, 1, 1))
    _same_world(labels, restored_labels)
