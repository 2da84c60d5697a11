"""Compact label IDs: any integer labels in, compact 0..N out, file values always recoverable."""

import numpy as np
import pytest

from tagcast.errors import TagcastError
from tagcast.model.labels import compact_labels, labels_from_array


@pytest.mark.parametrize("dtype", [np.uint8, np.int16, np.uint32, np.int64])
def test_round_trip_any_integer_dtype(dtype):
    rng = np.random.default_rng(0)
    info = np.iinfo(dtype)
    pool = np.array([0, info.max, 7, max(info.min, -5) if info.min < 0 else 3], dtype=dtype)
    arr = rng.choice(pool, size=(5, 6, 7))
    lv = labels_from_array(arr, affine=np.eye(4), spacing=(1, 1, 1))
    assert lv.values[0] == 0
    np.testing.assert_array_equal(lv.original(), arr)
    assert lv.original().dtype == arr.dtype
    assert lv.ids.dtype == np.uint8


def test_zero_is_anonymous_even_when_absent():
    ids, values = compact_labels(np.array([5, 9, 5]))
    assert values.tolist() == [0, 5, 9]
    assert ids.tolist() == [1, 2, 1]


def test_many_labels_use_uint16():
    arr = np.arange(300, dtype=np.uint32) * 1000
    ids, values = compact_labels(arr)
    assert ids.dtype == np.uint16 and len(values) == 300
    np.testing.assert_array_equal(values[ids], arr)


def test_compact_of_and_counts():
    lv = labels_from_array(np.array([[0, 40], [40, 7]]), affine=np.eye(4), spacing=(1, 1))
    assert lv.compact_of(40) == 2 and lv.compact_of(7) == 1 and lv.compact_of(0) == 0
    assert lv.counts().tolist() == [1, 1, 2]
    with pytest.raises(TagcastError, match="label 41 does not occur"):
        lv.compact_of(41)


def test_float_labels_must_be_integral():
    ids, values = compact_labels(np.array([0.0, 2.0, 2.0]))
    assert values.tolist() == [0, 2]
    with pytest.raises(TagcastError, match="must be integers"):
        compact_labels(np.array([0.5, 1.0]))
