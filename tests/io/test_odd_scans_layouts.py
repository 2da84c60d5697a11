"""The layouts real scans come in, written small at test time with the format libraries (pynrrd,
nibabel, tifffile), each checked the way the odd-scans corpus checks the real files
(``benchmarks/odd_scans_corpus.py``): tagcast's voxels against ITK's reading of the same file at
the same physical (LPS) points, the saved ``.seg.nrrd`` in the image's physical space through
slicerio and ITK, or one ``tagcast: error`` line and exit 2."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.odd_scans_corpus import compare_with_itk, itk_geometry, itk_image, same_grid, seeds_for
from tagcast.cli.main import main
from tagcast.errors import TagcastError
from tagcast.io import load_volume

itk = pytest.importorskip("itk")


def _rotation(deg_z: float, deg_x: float) -> np.ndarray:
    a, b = np.deg2rad(deg_z), np.deg2rad(deg_x)
    rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])
    rx = np.array([[1.0, 0, 0], [0, np.cos(b), -np.sin(b)], [0, np.sin(b), np.cos(b)]])
    return rz @ rx


def _ramp(shape, dtype="int16") -> np.ndarray:
    """Distinct values that show any flip or permutation."""
    i, j, k = np.indices(shape)
    return (7 * i - 3 * j + 11 * k - 20).astype(dtype)


def _nrrd(path, data, directions, origin=(10.0, -20.0, 30.0), space="left-posterior-superior",
          **header):
    import nrrd

    nrrd.write(str(path), data, {"space": space, "space directions": np.asarray(directions, float),
                                 "space origin": np.asarray(origin, float), **header})
    return path


def _layouts(folder):
    """name → file, one per layout."""
    data = _ramp((9, 7, 5))
    oblique = (_rotation(20, 12) * np.array([0.7, 0.9, 5.0])).T      # rows: axis vectors (mm)
    files = {
        "oblique LPS NRRD, 0.7x0.9 mm pixels, 5 mm slices": _nrrd(folder / "oblique.nrrd", data, oblique),
        "RAS NRRD": _nrrd(folder / "ras.nrrd", data, np.diag([0.8, 0.8, 5.0]),
                          space="right-anterior-superior"),
        "big-endian raw NRRD, flipped y": _nrrd(folder / "big.nrrd", data, np.diag([0.8, -0.8, 5.0]),
                                                endian="big", encoding="raw"),
    }
    import nrrd

    nrrd.write(str(folder / "nospace.nrrd"), data, {"spacings": [0.5, 0.6, 2.0]})   # microscopy, teem
    files["NRRD without a space (spacings only)"] = folder / "nospace.nrrd"
    files["NRRD in scanner-xyz space"] = _nrrd(folder / "scanner.nrrd", data, np.diag([1.0, 2.0, 3.0]),
                                               space="scanner-xyz")
    rng = np.random.default_rng(3)
    for dt in ("int8", "uint8", "int16", "uint16", "int32", "uint32", "float64"):
        if np.dtype(dt).kind in "iu":
            info = np.iinfo(dt)
            values = rng.integers(info.min, info.max, (6, 5, 4), endpoint=True).astype(dt)
        else:
            values = rng.normal(0, 1e3, (6, 5, 4))
        files[f"{dt} NRRD (full range)"] = _nrrd(folder / f"{dt}.nrrd", values,
                                                 np.diag([0.5, 0.6, 2.0]), encoding="gzip")
    import nibabel as nib

    img = nib.Nifti1Image(data.astype(">i2"), np.diag([-2.0, 2.0, 5.0, 1.0]))   # LAS, big endian
    img.header.set_slope_inter(0.5, -100.0)
    nib.save(img, str(folder / "las_scaled.nii"))
    files["big-endian NIfTI, LAS, scl_slope/inter"] = folder / "las_scaled.nii"
    return files


@pytest.fixture(scope="module")
def layouts(tmp_path_factory):
    return _layouts(tmp_path_factory.mktemp("layouts"))


def test_every_layout_puts_each_value_where_itk_does(layouts):
    wrong = {}
    for name, path in layouts.items():
        vol = load_volume(path)
        cmp = compare_with_itk(vol, itk_image(path), n=200)
        if cmp["off_grid"] or cmp["outside"] or cmp["differ"]:
            wrong[name] = cmp
    assert not wrong, wrong


def test_integer_files_keep_their_type_and_float64_becomes_float32(layouts):
    for dt in ("int8", "uint8", "int16", "uint16", "int32", "uint32"):
        assert load_volume(layouts[f"{dt} NRRD (full range)"]).data.dtype == np.dtype(dt)
    assert load_volume(layouts["float64 NRRD (full range)"]).data.dtype == np.float32


@pytest.mark.parametrize("name", ["oblique LPS NRRD, 0.7x0.9 mm pixels, 5 mm slices",
                                  "big-endian NIfTI, LAS, scl_slope/inter",
                                  "NRRD without a space (spacings only)",
                                  "NRRD in scanner-xyz space"])
def test_grow_saves_a_seg_nrrd_in_the_image_physical_space(layouts, tmp_path, name):
    """tagcast grow → .seg.nrrd: slicerio and ITK read it on the image's own grid, and the seed
    cube lands on object 1 at the same physical place."""
    import slicerio

    from benchmarks.odd_scans_corpus import seg_outcome
    from tagcast.io.writers import write_labels
    from tagcast.model.labels import labels_from_array

    path = layouts[name]
    vol = load_volume(path)
    seeds = seeds_for(vol)
    seeds_file = tmp_path / "seeds.nrrd"
    write_labels(labels_from_array(seeds, affine=vol.affine, spacing=vol.spacing,
                                   metadata={"source_grid": vol.metadata["source_grid"]}),
                 seeds_file, like=vol)
    seg = tmp_path / "grown.seg.nrrd"
    assert main(["grow", str(path), "--seeds", str(seeds_file), "-o", str(seg),
                 "--background", "2"]) == 0
    assert seg_outcome(seg, path, vol, seeds) == "ok"
    image = itk_image(path)
    ijk_to_lps = np.asarray(slicerio.read_segmentation(str(seg))["ijkToLPS"], float)
    assert same_grid(ijk_to_lps, itk_geometry(image), tuple(image.GetLargestPossibleRegion().GetSize()))


def test_qform_and_sform_that_disagree_are_said_not_silent(tmp_path, capsys):
    """nibabel (and tagcast) take the sform, ITK the qform: the same file shows in two places
    in two tools.  tagcast says so; it stays silent when they agree."""
    import nibabel as nib

    data = _ramp((6, 5, 4))
    sform = np.array([[-0.8, 0, 0, 40], [0, 0.8, 0, -30], [0, 0, 3, -10], [0, 0, 0, 1.0]])
    qform = np.array([[0.8, 0, 0, -40], [0, 0.8, 0, -30], [0, 0, 3, -10], [0, 0, 0, 1.0]])
    img = nib.Nifti1Image(data, sform)
    img.set_sform(sform, code=2)
    img.set_qform(qform, code=1)
    nib.save(img, str(tmp_path / "two.nii.gz"))
    vol = load_volume(tmp_path / "two.nii.gz")
    np.testing.assert_allclose(vol.affine[:3, 3], [40 - 0.8 * 5, -30, -10])    # the sform's
    said = [w for w in vol.metadata["warnings"] if "qform" in w]
    assert len(said) == 1 and "sform" in said[0] and "ITK" in said[0]
    assert main(["info", str(tmp_path / "two.nii.gz")]) == 0
    assert "qform (code 1) and sform (code 2)" in capsys.readouterr().err
    img.set_qform(sform, code=1)                          # the two agree: nothing to say
    nib.save(img, str(tmp_path / "one.nii.gz"))
    assert not [w for w in load_volume(tmp_path / "one.nii.gz").metadata["warnings"] if "qform" in w]


def test_an_rgb_tiff_stack_is_refused_in_one_line_that_says_how_to_make_it_grey(tmp_path, capsys):
    import tifffile

    rgb = np.random.default_rng(0).integers(0, 255, (5, 8, 9, 3)).astype(np.uint8)
    tifffile.imwrite(str(tmp_path / "cells_rgb.tif"), rgb, photometric="rgb")
    with pytest.raises(TagcastError, match="colour"):
        load_volume(tmp_path / "cells_rgb.tif")
    assert main(["info", str(tmp_path / "cells_rgb.tif")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tagcast: error: ")
    assert "cells_rgb.tif" in err[0] and "RGB" in err[0] and "5 pages" in err[0] and "grey" in err[0]
