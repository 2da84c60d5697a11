"""A NIfTI (any non-zarr) input of the dask engine is copied into scratch once: the copy
``open_chunked`` makes for the workers is the filters' raw store too (it was copied a second
time into ``input_raw.zarr`` before the filters).  Counted in bytes written to the scratch
stores, in this process (block tasks run synchronously without a cluster); the labels stay
the in-memory engine's, voxel for voxel."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("dask.array")
pytest.importorskip("zarr")

import nibabel as nib  # noqa: E402
from tagcast.dask_engine import run_chunked  # noqa: E402
from tagcast.io import chunked as io_chunked  # noqa: E402
from tagcast.segmentation import SegmentParams, segment  # noqa: E402
from tagcast.segmentation.chunked import _blocks  # noqa: E402

CHUNK = 24


def _volume() -> np.ndarray:
    """48³ MR-like float32 (positive: the Potts field, the inner background and the
    splits run, as the bench's phantom): two classes of balls on a background, noise."""
    n = 48
    x, y, z = np.mgrid[:n, :n, :n]
    img = np.full((n, n, n), 100.0, np.float32)
    img[(x - 12) ** 2 + (y - 14) ** 2 + (z - 20) ** 2 < 8 ** 2] = 300
    img[(x - 36) ** 2 + (y - 34) ** 2 + (z - 26) ** 2 < 8 ** 2] = 300
    img[(x - 24) ** 2 + (y - 30) ** 2 + (z - 10) ** 2 < 6 ** 2] = 600
    img += np.random.default_rng(3).normal(0, 20, img.shape).astype(np.float32)
    return img


def _written(monkeypatch) -> Counter:
    """Bytes written per scratch store name: every block task writes through ``Store.write``,
    the staging copy through ``stage_array`` (counted by the slabs it was given)."""
    counts: Counter = Counter()
    store_write = _blocks.Store.write
    stage = io_chunked.stage_array

    def write(self, region, data):
        counts[Path(self.path).name] += np.asarray(data).nbytes
        return store_write(self, region, data)

    def stage_array(data, path, chunks, **kw):
        counts[Path(path).name] += np.asarray(data).nbytes
        return stage(data, path, chunks, **kw)

    monkeypatch.setattr(_blocks.Store, "write", write)
    monkeypatch.setattr(io_chunked, "stage_array", stage_array)
    return counts


def _run(src, tmp_path, name):
    vol = io_chunked.open_chunked(src, chunks=(CHUNK,) * 3, scratch=tmp_path / name)
    res = run_chunked(vol, k=5, params=SegmentParams(), chunks=None, scratch=tmp_path / name)
    return vol, res.labels.read(tuple(slice(0, n) for n in res.labels.grid.shape)), res


def test_a_nifti_input_is_copied_once_and_the_labels_are_memorys(tmp_path, monkeypatch):
    img = _volume()
    src = tmp_path / "vol.nii"
    nib.save(nib.Nifti1Image(img, np.eye(4)), str(src))
    counts = _written(monkeypatch)
    vol, labels, res = _run(src, tmp_path, "run")
    assert vol.staged
    # the input's bytes reach scratch once: the staging copy, and no second raw store
    assert counts["input.zarr"] == img.nbytes
    assert counts["input_raw.zarr"] == 0, counts
    input_dtype_bytes = sum(v for k, v in counts.items() if k.startswith("input"))
    assert input_dtype_bytes == img.nbytes
    # the (min, max) counted while copying: the stage's attribute, as the block pass gave it
    import zarr

    attr = zarr.open_array(str(tmp_path / "run" / "input.zarr"), mode="r").attrs[
        io_chunked.RANGE_ATTR]
    assert attr == [float(img.min()), float(img.max())]
    mem = segment(img, k=5, params=SegmentParams())
    assert np.array_equal(labels, mem.labels)
    assert len(res.objects) == len(mem.objects) >= 3
    assert res.engine["tasks"] > 0


def test_an_ome_zarr_input_still_gets_its_one_raw_copy(tmp_path, monkeypatch):
    """A zarr input is read in place (not staged): the filters' raw store is its one copy,
    and the labels equal the NIfTI run's."""
    from tagcast.io.zarr_io import write_ome_zarr
    from tagcast.model.volume import Volume

    img = _volume()
    src = tmp_path / "vol.ome.zarr"
    write_ome_zarr(src, Volume(data=img, spacing=(1.0,) * 3, affine=np.eye(4),
                               source_orientation="RAS"), chunks=CHUNK, n_levels=1)
    counts = _written(monkeypatch)
    vol, labels, _ = _run(src, tmp_path, "run")
    assert not vol.staged
    assert counts["input.zarr"] == 0 and counts["input_raw.zarr"] == img.nbytes
    nib.save(nib.Nifti1Image(img, np.eye(4)), str(tmp_path / "vol.nii"))
    _, from_nifti, _ = _run(tmp_path / "vol.nii", tmp_path, "run2")
    assert np.array_equal(labels, from_nifti)


def test_a_staged_store_without_its_range_is_read_for_it(tmp_path):
    """A caller's staged store without the copy's (min, max) attribute: one read-only pass
    finds it; same labels."""
    import dask.array as da
    import zarr
    from tagcast.segmentation.chunked import from_zarr, segment_chunked

    img = _volume()
    store = io_chunked.stage_array(img, tmp_path / "input.zarr", (CHUNK,) * 3)
    del zarr.open_array(str(store), mode="r+").attrs[io_chunked.RANGE_ATTR]
    res = segment_chunked(from_zarr(store), k=5, params=SegmentParams(),
                          scratch=tmp_path / "s", staged=store)
    ref = segment_chunked(da.from_array(img, chunks=CHUNK), k=5, params=SegmentParams(),
                          scratch=tmp_path / "r")
    read = lambda r: r.labels.read(tuple(slice(0, n) for n in r.labels.grid.shape))  # noqa: E731
    assert np.array_equal(read(res), read(ref))
    assert (tmp_path / "input.zarr").is_dir()  # the caller's store is left in place
