"""The dask engine's inputs: every format opens as a dask array equal to ``load_volume``'s data
(tagcast's RAS+ order), zarr levels read in place by the blocks, the others staged."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("dask")
zarr = pytest.importorskip("zarr")
nrrd = pytest.importorskip("nrrd")
nib = pytest.importorskip("nibabel")

import tagcast  # noqa: E402
from tagcast.io.chunked import open_chunked  # noqa: E402


def _data():
    return np.random.default_rng(0).integers(0, 1000, (20, 18, 17)).astype(np.int16)


def _write(kind, path, data):
    if kind == "nifti":  # stored LPS: the reader flips x and y into RAS+
        nib.save(nib.Nifti1Image(data, np.diag([-1.0, -1.0, 1.0, 1.0])), str(path))
    elif kind == "nrrd":
        nrrd.write(str(path), data, {"space": "left-posterior-superior",
                                     "space directions": np.eye(3).tolist(),
                                     "space origin": [0.0, 0.0, 0.0]})
    elif kind == "zarr":  # a plain zarr array, (z, y, x) as the zarr ecosystem orders axes
        arr = zarr.create_array(store=str(path), shape=data.shape[::-1], chunks=(8, 8, 8),
                                dtype=data.dtype)
        arr[...] = data.transpose(2, 1, 0)
    else:
        from tagcast.io.zarr_io import write_ome_zarr
        from tagcast.model.volume import Volume

        write_ome_zarr(path, Volume(data=data, spacing=(1.0, 1.0, 1.0), affine=np.eye(4),
                                    source_orientation="RAS"), chunks=8, n_levels=2)


@pytest.mark.parametrize("kind, name", [("nifti", "v.nii.gz"), ("nrrd", "v.nrrd"),
                                        ("zarr", "v.zarr"), ("ome", "v.ome.zarr")])
def test_every_input_opens_as_load_volume_reads_it(kind, name, tmp_path):
    path = tmp_path / name
    _write(kind, path, _data())
    ref = tagcast.load_volume(path)
    vol = open_chunked(path, chunks=(16, 16, 16), scratch=tmp_path / "scratch")
    assert vol.staged == (kind in ("nifti", "nrrd"))
    assert vol.data.chunksize == (16, 16, 16)
    np.testing.assert_array_equal(vol.data.compute(scheduler="sync"), ref.data)
    np.testing.assert_allclose(vol.affine, ref.affine)
    assert vol.spacing == pytest.approx(ref.spacing)
