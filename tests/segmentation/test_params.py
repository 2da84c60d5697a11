"""SegmentParams: JSON round trip, strict keys, validation."""

import pytest

from tagcast.segmentation import SegmentationError, SegmentParams


def test_json_round_trip():
    p = SegmentParams(kmeans_rounds=4, fisher="sum", epsilon_mm=None)
    q = SegmentParams.from_json(p.to_json())
    assert q == p and q.kmeans_rounds == 4 and q.epsilon_mm is None


def test_unknown_key_is_an_error_naming_it():
    with pytest.raises(SegmentationError, match="kmeans_round"):
        SegmentParams.from_json('{"kmeans_round": 3}')


@pytest.mark.parametrize("bad", [{"fisher": "yes"}, {"vote_iterations": -1}, {"som_rows": 1.5},
                                 {"clip_percentiles": [50, 10]}, {"edges": 1},
                                 {"epsilon_mm": -3}])
def test_bad_values_rejected_with_the_field_name(bad):
    (name,) = bad
    with pytest.raises(SegmentationError, match=name):
        SegmentParams.from_dict(bad)


def test_not_json():
    with pytest.raises(SegmentationError, match="JSON"):
        SegmentParams.from_json("{nope")
