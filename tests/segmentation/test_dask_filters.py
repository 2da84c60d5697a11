"""The chunked engine's 1.1 filters on the staged input: the same values as the whole-image
filters, block by block with halos (chunks that do not divide the shape; one filter and two
chained), and the input read into the raw store once with its range."""

from __future__ import annotations

import numpy as np
import pytest

da = pytest.importorskip("dask.array")
pytest.importorskip("zarr")

from tagcast.segmentation import SegmentParams, segment  # noqa: E402
from tagcast.segmentation.chunked import segment_chunked  # noqa: E402
from tagcast.segmentation.chunked._blocks import Grid, Store  # noqa: E402
from tagcast.segmentation.chunked.features import filter_stores, stage_input  # noqa: E402
from tagcast.segmentation.preprocess import highpass, lowpass  # noqa: E402


def _image(shape=(37, 30, 26), seed=0):
    rng = np.random.default_rng(seed)
    img = rng.normal(100, 20, shape).astype(np.float32)
    img[5:20, 8:25, 4:20] += 300
    img[22:33, 3:12, 10:24] += 600
    return img


def _whole(store):
    return store.read(tuple(slice(0, n) for n in store.grid.shape))


@pytest.mark.parametrize("params", [
    SegmentParams(),  # the default: the 3×3×3 median
    SegmentParams(lowpass="gaussian", lowpass_sigma=1.0, highpass_amount=0.5,
                  highpass_sigma=1.5),  # two filters chained, each with its own halo
    SegmentParams(lowpass="median", median_size=5),
])
def test_filters_on_the_staged_input_equal_the_whole_image_filters(params, tmp_path):
    img = _image()
    grid = Grid(img.shape, (16, 16, 16))
    raw = Store(tmp_path / "raw.zarr", grid, img.dtype)
    lo_hi = stage_input(da.from_array(img, chunks=16), raw)
    assert lo_hi == (img.min(), img.max())
    np.testing.assert_array_equal(_whole(raw), img)
    got = _whole(filter_stores(raw, params, tmp_path))
    ref = img
    if params.lowpass != "none":
        ref = lowpass(ref, method=params.lowpass, sigma=params.lowpass_sigma,
                      size=params.median_size)
    if params.highpass_amount > 0:
        ref = highpass(ref, amount=params.highpass_amount, sigma=params.highpass_sigma)
    np.testing.assert_array_equal(got, np.asarray(ref, np.float32))


def test_without_filters_the_raw_store_is_the_filtered_one(tmp_path):
    img = _image().astype(np.int16)
    grid = Grid(img.shape, (16, 16, 16))
    raw = Store(tmp_path / "raw.zarr", grid, img.dtype)
    stage_input(da.from_array(img, chunks=16), raw)
    assert filter_stores(raw, SegmentParams(lowpass="none"), tmp_path) is raw


@pytest.mark.parametrize("changes", [{"lowpass": "none"},
                                     {"lowpass": "gaussian", "highpass_amount": 0.5}])
def test_labels_as_in_memory_with_other_filters(changes, tmp_path):
    img = _image(seed=1)
    params = SegmentParams(**changes)
    res = segment_chunked(da.from_array(img, chunks=16), k=3, params=params, scratch=tmp_path)
    ref = segment(img, k=3, params=params)
    np.testing.assert_array_equal(_whole(res.labels), ref.labels)
