"""The LUT model (app/lut.py): entries, validation, GPU arrays by compact ID, plain-data round trip."""

from __future__ import annotations

import numpy as np
import pytest

from tagcast.errors import TagcastError
from tagcast.model.labels import compact_labels
from tagcast.model.lut import OBJECT_MODES, LookupTable, LutEntry, default_colour


def _lut():
    lut = LookupTable(name="t")
    lut.entries[5] = LutEntry(5, "liver", (1.0, 0.0, 0.0, 0.5), True, "dvr")
    lut.entries[70000] = LutEntry(70000, "cell", (0.0, 1.0, 0.0, 1.0), True, "iso", (100.0, 300.0))
    lut.entries[-3] = LutEntry(-3, "neg", (0.0, 0.0, 1.0, 0.0), True, "mip")
    return lut


@pytest.mark.parametrize("kwargs,match", [
    ({"rgba": (1.5, 0, 0, 1)}, "colour"),
    ({"rgba": (1, 0)}, "colour"),
    ({"rgba": (float("nan"), 0, 0, 1)}, "colour"),
    ({"mode": "volume"}, "unknown mode"),
    ({"ramp": (5.0, 5.0)}, "ramp"),
])
def test_entry_validation(kwargs, match):
    with pytest.raises(TagcastError, match=match):
        LutEntry(1, "x", **kwargs)


def test_entry_rgb_gets_opaque_alpha_and_focus():
    e = LutEntry(2, "x", (0.1, 0.2, 0.3))
    assert e.rgba == (0.1, 0.2, 0.3, 1.0) and e.in_focus
    assert not LutEntry(2, "x", (0.1, 0.2, 0.3, 0.0)).in_focus
    assert not LutEntry(2, "x", (0.1, 0.2, 0.3, 1.0), visible=False).in_focus


def test_gpu_arrays_follow_compact_ids():
    labels = np.array([0, 70000, -3, 5, 12])
    ids, values = compact_labels(labels)
    assert values.tolist() == [0, -3, 5, 12, 70000]
    lut = _lut()
    rgba = lut.rgba_array(values)
    assert rgba.shape == (5, 4) and rgba.dtype == np.float32
    assert rgba[0].tolist() == [0, 0, 0, 0]                              # anonymous
    assert rgba[2].tolist() == [1, 0, 0, 0.5]                            # value 5
    assert rgba[4].tolist() == [0, 1, 0, 1]                              # value 70000
    # not in the table: the colour its row will get (the new-row rule, as ViewerState.entry)
    from tagcast.model.distinct_colour import new_row_colours

    assert np.allclose(rgba[3], new_row_colours(lut, values)[12])
    assert lut.focus_array(values).tolist() == [False, False, True, True, True]   # -3 has alpha 0
    assert lut.mode_array(values).tolist() == [0, OBJECT_MODES.index("mip"), 0, 0, OBJECT_MODES.index("iso")]
    assert lut.ramp_array(values)[4].tolist() == [100.0, 300.0]
    assert lut.ramp_array(values)[2].tolist() == [0.0, 0.0]
    # the colour of each voxel is what the table says for the voxel's file value
    assert np.allclose(rgba[ids][3], [1, 0, 0, 0.5])


def test_edits_validate_and_bump_revision():
    lut = _lut()
    r0 = lut.revision
    lut.update(5, rgba=(0.0, 0.0, 0.0, 1.0), mode="contour")
    assert lut.entry(5).mode == "contour" and lut.revision == r0 + 1
    with pytest.raises(TagcastError):
        lut.update(5, rgba=(2.0, 0.0, 0.0, 1.0))
    assert lut.entry(5).rgba == (0.0, 0.0, 0.0, 1.0)                     # failed edit changed nothing
    with pytest.raises(TagcastError, match="no object with label 99"):
        lut.entry(99)
    lut.set_focus([5])
    assert [v for v, e in lut.entries.items() if e.visible] == [5]
    lut.set_entry(LutEntry(8, "new", (1, 1, 1, 1)))
    assert lut.entry(8).name == "new" and lut.revision == r0 + 3


def test_for_values_and_copy_are_independent():
    lut = LookupTable.for_values([0, 3, 300], names={3: "three"})
    assert sorted(lut.entries) == [3, 300]
    assert lut.entry(3).name == "three" and lut.entry(300).name == "label 300"
    other = lut.copy()
    other.update(3, name="changed")
    assert lut.entry(3).name == "three"


def test_default_colour_is_deterministic_and_valid():
    cols = [default_colour(v) for v in range(1, 400)]
    assert cols == [default_colour(v) for v in range(1, 400)]
    assert all(0 <= c <= 1 for col in cols for c in col)
    assert len(set(cols)) > 350
    assert default_colour(0) == (0.0, 0.0, 0.0, 0.0)


def test_dict_round_trip():
    lut = _lut()
    back = LookupTable.from_dict(lut.to_dict())
    assert back.to_dict() == lut.to_dict()
    assert back.entry(70000).ramp == (100.0, 300.0)


@pytest.mark.parametrize("objects,match", [
    ([{"label": 1, "rgba": [1, 0, 0]}, {"label": 1, "rgba": [0, 1, 0]}], "object #2: label 1 appears twice"),
    ([{"label": 1}], "object #1: each object needs"),
    (["nope"], "object #1"),
    ([{"label": 1.5, "rgba": [1, 0, 0]}], "label must be an integer"),
    ([{"label": True, "rgba": [1, 0, 0]}], "label must be an integer"),
    ([{"label": 1, "rgba": "red"}], "rgba must be a list"),
    ([{"label": 1, "rgba": [1, 0, True]}], "rgba must be a list"),
    ([{"label": 1, "rgba": [1, 0, 0], "name": 7}], "name must be a string"),
    ([{"label": 1, "rgba": [1, 0, 0], "visible": "false"}], "visible must be true or false"),
    ([{"label": 1, "rgba": [1, 0, 0], "mode": 3}], "mode must be a string"),
    ([{"label": 1, "rgba": [1, 0, 0], "ramp": [1]}], "ramp"),
    ([{"label": 1, "rgba": [1, 0, 0], "ramp": [3, 1]}], "ramp high"),
])
def test_from_dict_errors(objects, match):
    with pytest.raises(TagcastError, match=match):
        LookupTable.from_dict({"format": "tagcast-lut", "objects": objects})


def test_from_dict_accepts_integral_float_and_string_labels():
    lut = LookupTable.from_dict({"format": "tagcast-lut", "objects": [
        {"label": 2.0, "rgba": [1, 0, 0]}, {"label": " 7 ", "rgba": [0, 1, 0, 0.5]}]})
    assert sorted(lut.entries) == [2, 7]


def test_from_dict_rejects_other_documents():
    for doc in ([], {"format": "other"}, {"format": "tagcast-lut", "objects": {}}):
        with pytest.raises(TagcastError):
            LookupTable.from_dict(doc)
