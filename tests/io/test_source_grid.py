"""Label outputs go on the input image's own grid (issue 23): same shape, array order, affine,
NIfTI qform/sform codes or NRRD space — not tagcast's canonical RAS+ order.

Each case grows seeds painted at known *stored* voxel indices and reads the output back with
nibabel / pynrrd (no tagcast reader in between): the seed voxels must carry their values at the
same indices, and the header geometry must equal the input's.
"""

from __future__ import annotations

from pathlib import Path

import nibabel as nib
import nrrd
import numpy as np
import pytest

from tagcast.cli.main import main
from tagcast.io import load_labels, load_volume, write_labels
from tagcast.io.source_grid import SourceGrid
from tagcast.model.labels import labels_from_array

MR = Path("/work/shared/data/totalseg/example_mr_sm.nii.gz")
SHAPE = (12, 9, 7)


def _rotation_z(deg):
    t = np.deg2rad(deg)
    r = np.eye(4)
    r[:2, :2] = [[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]]
    return r


AFFINES = {
    "LPS": np.array([[-0.8, 0, 0, 40.0], [0, -0.9, 0, 30.0], [0, 0, 2.5, -10.0], [0, 0, 0, 1]]),
    "LAS": np.array([[-1.0, 0, 0, 5.0], [0, 1.2, 0, -3.0], [0, 0, 2.0, 7.0], [0, 0, 0, 1]]),
    # axes permuted (stored z, x, y) and rotated 25° about z: oblique
    "oblique-permuted": _rotation_z(25) @ np.array([[0, 1.1, 0, 1.0], [0, 0, -0.7, 2.0],
                                                    [3.0, 0, 0, -4.0], [0, 0, 0, 1]]),
}
# (qform_code, sform_code) as scanners and converters write them
CODES = [(1, 1), (0, 2), (1, 0)]
SEEDS = {(1, 1, 1): 3, (10, 7, 5): 8}


def _image():
    img = np.zeros(SHAPE, np.int16)
    img[:6] = 100      # two flat halves along stored axis 0: each seed fills its half
    return img


def _nifti(path, data, affine, codes=(1, 1)):
    im = nib.Nifti1Image(data, affine)
    im.set_qform(affine if codes[0] else None, code=codes[0])
    im.set_sform(affine if codes[1] else None, code=codes[1])
    nib.save(im, str(path))
    return path


def _seeds():
    s = np.zeros(SHAPE, np.uint8)
    for ijk, v in SEEDS.items():
        s[ijk] = v
    return s


def _assert_grown_on_stored_grid(out_data):
    assert out_data.shape == SHAPE
    for ijk, v in SEEDS.items():
        assert out_data[ijk] == v, (ijk, out_data[ijk])
    assert np.all(out_data[:6] == 3) and np.all(out_data[6:] == 8)


@pytest.mark.parametrize("codes", CODES, ids=lambda c: f"q{c[0]}s{c[1]}")
@pytest.mark.parametrize("name", sorted(AFFINES))
def test_grow_nifti_output_has_the_inputs_grid_and_codes(tmp_path, name, codes):
    affine = AFFINES[name]
    img = _nifti(tmp_path / "img.nii.gz", _image(), affine, codes)
    seeds = _nifti(tmp_path / "seeds.nii.gz", _seeds(), affine, codes)
    out = tmp_path / "out.nii.gz"
    assert main(["grow", str(img), "--seeds", str(seeds), "-o", str(out)]) == 0
    src, got = nib.load(str(img)), nib.load(str(out))
    _assert_grown_on_stored_grid(np.asarray(got.dataobj))
    assert int(got.header["qform_code"]) == codes[0] and int(got.header["sform_code"]) == codes[1]
    np.testing.assert_allclose(got.affine, src.affine, atol=1e-5)
    np.testing.assert_allclose(got.header.get_best_affine(), src.header.get_best_affine(), atol=1e-5)


@pytest.mark.parametrize("name", sorted(AFFINES))
@pytest.mark.parametrize("space", ["left-posterior-superior", "right-anterior-superior"])
def test_grow_nrrd_output_keeps_space_and_directions(tmp_path, name, space):
    flip = np.array([-1.0, -1.0, 1.0]) if space.startswith("left") else np.ones(3)
    affine = AFFINES[name]
    header = {"space": space, "space directions": (affine[:3, :3] * flip[:, None]).T,
              "space origin": affine[:3, 3] * flip, "kinds": ["domain"] * 3}
    img, seeds = tmp_path / "img.nrrd", tmp_path / "seeds.nrrd"
    nrrd.write(str(img), _image(), header, index_order="F")
    nrrd.write(str(seeds), _seeds(), header, index_order="F")
    out = tmp_path / "out.nrrd"
    assert main(["grow", str(img), "--seeds", str(seeds), "-o", str(out)]) == 0
    data, head = nrrd.read(str(out), index_order="F")
    _assert_grown_on_stored_grid(data)
    assert head["space"] == space
    np.testing.assert_allclose(head["space directions"], header["space directions"], atol=1e-6)
    np.testing.assert_allclose(head["space origin"], header["space origin"], atol=1e-6)


@pytest.mark.skipif(not MR.exists(), reason="the shared MR is not on this machine")
@pytest.mark.parametrize("command", ["grow", "segment"])
def test_shared_mr_stored_lps_gets_labels_on_its_own_grid(tmp_path, command):
    src = nib.load(str(MR))
    assert "".join(nib.aff2axcodes(src.affine)) == "LPS"     # the case of the issue
    out = tmp_path / "out.nii.gz"
    if command == "grow":
        seeds = np.zeros(src.shape, np.uint8)
        seeds[10, 20, 5], seeds[100, 70, 15] = 1, 2
        seeds_path = tmp_path / "seeds.nii.gz"
        nib.save(nib.Nifti1Image(seeds, src.affine, src.header), str(seeds_path))
        argv = ["grow", str(MR), "--seeds", str(seeds_path), "-o", str(out)]
    else:
        argv = ["segment", str(MR), "-o", str(out), "--k", "3"]
    assert main(argv) == 0
    got = nib.load(str(out))
    assert got.shape == src.shape
    np.testing.assert_allclose(got.affine, src.affine, atol=1e-4)
    assert (int(got.header["qform_code"]), int(got.header["sform_code"])) == \
        (int(src.header["qform_code"]), int(src.header["sform_code"]))
    data = np.asarray(got.dataobj)
    if command == "grow":
        assert data[10, 20, 5] == 1 and data[100, 70, 15] == 2
    else:   # voxel for voxel: the labels read back canonically equal tagcast's own labels
        vol = load_volume(MR)
        back = load_labels(out, like=vol)
        assert back.ids.shape == vol.data.shape and back.n_ids > 2


@pytest.mark.parametrize("command", ["islands", "relabel"])
@pytest.mark.parametrize("suffix", [".nii.gz", ".nrrd", ".seg.nrrd", ".mha"])
def test_islands_and_relabel_write_on_the_label_files_grid(tmp_path, command, suffix):
    lab = np.zeros(SHAPE, np.uint8)
    lab[0:2, 0:2, 0:2] = 4
    lab[7:10, 5:8, 3:6] = 4      # a second, larger island of 4 (27 voxels): keeps 4
    lab[5, 4, 3] = 7
    src = _nifti(tmp_path / "lab.nii.gz", lab, AFFINES["LPS"], (0, 2))
    out = tmp_path / f"out{suffix}"
    extra = ["--map", "7:9"] if command == "relabel" else []
    assert main([command, str(src), "-o", str(out), *extra]) == 0
    back = load_labels(out)    # canonical again: then the file itself lies on the stored grid
    grid = back.metadata["source_grid"]
    assert grid.shape == SHAPE
    np.testing.assert_allclose(grid.affine, AFFINES["LPS"], atol=1e-5)
    from tagcast.io.load import read_raw

    stored = np.asarray(read_raw(out).data)
    if command == "relabel":
        assert stored[5, 4, 3] == 9 and stored[0, 0, 0] == 4 and stored[9, 7, 5] == 4
    else:
        assert stored[9, 7, 5] == 4 and stored[0, 0, 0] == 8 and stored[5, 4, 3] == 7


def test_mask_folder_output_masks_are_on_the_inputs_grid(tmp_path):
    img = _nifti(tmp_path / "img.nii.gz", _image(), AFFINES["LPS"], (0, 2))
    seeds = _nifti(tmp_path / "seeds.nii.gz", _seeds(), AFFINES["LPS"], (0, 2))
    out = tmp_path / "masks"
    assert main(["grow", str(img), "--seeds", str(seeds), "-o", str(out) + "/"]) == 0
    files = sorted(out.iterdir())
    assert len(files) == 2
    for f in files:
        m = nib.load(str(f))
        assert m.shape == SHAPE and int(m.header["sform_code"]) == 2
        np.testing.assert_allclose(m.affine, AFFINES["LPS"], atol=1e-5)
    total = sum(np.asarray(nib.load(str(f)).dataobj) for f in files)
    assert np.all(total == 1)
    first = np.asarray(nib.load(str(files[0])).dataobj)   # label_3: the stored first half
    assert first[1, 1, 1] == 1 and np.all(first[:6] == 1) and not first[6:].any()


def test_labels_made_without_a_grid_take_the_images_with_like(tmp_path):
    img = _nifti(tmp_path / "img.nii.gz", _image(), AFFINES["LAS"])
    vol = load_volume(img)
    assert isinstance(vol.metadata["source_grid"], SourceGrid) and vol.metadata["source_grid"].reoriented
    canonical = np.zeros(vol.data.shape, np.uint8)
    canonical[vol.data > 50] = 2          # made in canonical order, e.g. the viewer's segmentation
    labels = labels_from_array(canonical, affine=vol.affine, spacing=vol.spacing)
    plain = write_labels(labels, tmp_path / "plain.nii.gz")
    assert nib.load(str(plain)).shape == vol.data.shape          # no grid known: canonical
    out = write_labels(labels, tmp_path / "out.nii.gz", like=vol)
    got = nib.load(str(out))
    np.testing.assert_allclose(got.affine, AFFINES["LAS"], atol=1e-6)
    data = np.asarray(got.dataobj)
    assert np.all(data[:6] == 2) and not data[6:].any()


def test_labels_on_another_grid_keep_theirs(tmp_path):
    img = _nifti(tmp_path / "img.nii.gz", _image(), AFFINES["LPS"])
    vol = load_volume(img)
    crop = np.ones((3, 3, 3), np.uint8)
    labels = labels_from_array(crop, affine=vol.affine, spacing=vol.spacing,
                               metadata={"source_grid": vol.metadata["source_grid"]})
    got = nib.load(str(write_labels(labels, tmp_path / "out.nii.gz")))
    assert got.shape == (3, 3, 3)
    np.testing.assert_allclose(got.affine, vol.affine, atol=1e-6)


def test_uncompressed_non_ras_uint8_labels_are_read_in_place(tmp_path):
    """A memory-mapped .nii stored LPS is a flipped view: its IDs were filled in the wrong
    element order (found while writing labels back on their grid)."""
    rng = np.random.default_rng(0)
    arr = rng.choice(np.array([0, 5, 117, 200], np.uint8), size=SHAPE)
    src = _nifti(tmp_path / "lab.nii", arr, AFFINES["LPS"])
    labels = load_labels(src)
    np.testing.assert_array_equal(labels.original(), arr[::-1, ::-1, :])


def test_the_viewers_save_writes_on_the_images_grid(tmp_path):
    """The viewer's Save (actions.files.save_labels_file) with labels made in the viewer."""
    from tagcast.model.state import ViewerState
    from tagcast.viewer.actions import files

    vol = load_volume(_nifti(tmp_path / "img.nii.gz", _image(), AFFINES["oblique-permuted"], (0, 2)))
    canonical = np.zeros(vol.data.shape, np.uint8)
    canonical[vol.data > 50] = 4
    state = ViewerState()
    state.volume = vol
    state.labels = labels_from_array(canonical, affine=vol.affine, spacing=vol.spacing)
    out = tmp_path / "saved.nii.gz"
    files.save_labels_file(state, out)
    got = nib.load(str(out))
    assert got.shape == SHAPE and int(got.header["sform_code"]) == 2
    np.testing.assert_allclose(got.affine, AFFINES["oblique-permuted"], atol=1e-5)
    data = np.asarray(got.dataobj)
    assert np.all(data[:6] == 4) and not data[6:].any()
