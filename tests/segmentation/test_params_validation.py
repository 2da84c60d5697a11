"""SegmentParams refuses every bad --params value of issue 14 with a SegmentationError naming the
field (each case escaped before as ValueError, TypeError or MemoryError, or was accepted)."""

import pytest

from tagcast.segmentation import SegmentationError, SegmentParams
from tagcast.segmentation import params as params_module


@pytest.mark.parametrize("bad", [
    {"clip_percentiles": "ab"}, {"clip_percentiles": [1, 2, 3]}, {"clip_percentiles": [1]},
    {"clip_percentiles": [0, float("nan")]}, {"clip_percentiles": [True, 50]},
    {"fisher_ambiguity": "x"}, {"fisher_ambiguity": None}, {"fisher_ambiguity": float("nan")},
    {"seed": "x"}, {"seed": 1.5}, {"seed": -1}, {"seed": True}, {"seed": 2**64},
    {"som_rows": 100000}, {"som_cols": 100000}, {"som_steps": 10**12}, {"som_steps": 1e12},
    {"som_refine_steps": 10**12}, {"kmeans_rounds": 10**9}, {"vote_iterations": 10**9},
    {"median_size": 501}, {"bias_degree": 50},
    {"highpass_sigma": float("inf")}, {"lowpass_sigma": "1"}, {"epsilon_mm": True},
    {"epsilon_mm": float("inf")},
])
def test_bad_values_are_a_segmentation_error_naming_the_field(bad):
    (name,) = bad
    with pytest.raises(SegmentationError, match=name):
        SegmentParams.from_dict(bad)


def test_the_default_and_benchmark_settings_stay_valid():
    SegmentParams()
    SegmentParams(som_rows=14, som_cols=14, som_steps=200_000, kmeans_rounds=10, seed=2**32)


def test_the_som_must_fit_the_machine(monkeypatch):
    monkeypatch.setattr(params_module, "_physical_memory", lambda: 64 * 2**20)
    with pytest.raises(SegmentationError, match="GiB"):
        SegmentParams(som_steps=10**7, som_refine_steps=10**7)


@pytest.mark.parametrize("text, match", [
    (b"\xff\xfe{\x00}", "not UTF-8"),
    ("[" * 100_000 + "]" * 100_000, "nested too deeply|not valid JSON"),
    ('{"seed": ' + "9" * 5000 + "}", "thousands of digits"),
])
def test_unreadable_json_is_a_segmentation_error(text, match):
    with pytest.raises(SegmentationError, match=match):
        SegmentParams.from_json(text)
