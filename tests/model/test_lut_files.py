"""LUT files: our JSON, 3D Slicer colour tables, ITK-SNAP label descriptions (app/lut_files.py)."""

from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tagcast.errors import TagcastError
from tagcast.model.lut import LookupTable, LutEntry
from tagcast.model.lut_files import detect_format, format_itksnap, format_slicer, load_lut, save_lut


def _sample_lut() -> LookupTable:
    lut = LookupTable(name="sample")
    lut.entries[1] = LutEntry(1, "liver", (1.0, 0.5, 0.25, 0.5), True, "dvr")
    lut.entries[7] = LutEntry(7, "left kidney", (0.2, 0.4, 0.6, 1.0), False, "iso")
    lut.entries[300] = LutEntry(300, "cell \"A\" ünïcode", (0.0, 1.0, 0.0, 0.25), True, "mip", (100.0, 400.0))
    lut.entries[65535] = LutEntry(65535, "last", (0.1, 0.2, 0.3, 0.0), True, "contour")
    return lut


def _bytes(rgba):
    return tuple(round(c * 255) for c in rgba)


# ---- round trips ------------------------------------------------------------------------------
def test_json_round_trip_keeps_everything(tmp_path):
    lut = _sample_lut()
    path = save_lut(lut, tmp_path / "t.json")
    back = load_lut(path)
    assert back.to_dict() == lut.to_dict()


def test_slicer_round_trip_keeps_values_names_and_colours_to_1_255(tmp_path):
    lut = _sample_lut()
    back = load_lut(save_lut(lut, tmp_path / "t.ctbl"))
    assert sorted(back.entries) == [1, 7, 300, 65535]
    for v, e in lut.entries.items():
        assert _bytes(back.entry(v).rgba) == _bytes(e.rgba)
    # Slicer names are single tokens: spaces become underscores (as Slicer itself writes them)
    assert back.entry(7).name == "left_kidney"
    assert back.entry(1).name == "liver"


def test_slicer_file_layout(tmp_path):
    path = save_lut(_sample_lut(), tmp_path / "t.txt")
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# Color table file")
    assert "0 Background 0 0 0 0" in lines
    assert "1 liver 255 128 64 128" in lines
    assert "7 left_kidney 51 102 153 255" in lines
    assert "65535 last 26 51 76 0" in lines


def test_itksnap_round_trip_keeps_names_with_spaces_visibility_and_alpha(tmp_path):
    lut = _sample_lut()
    path = save_lut(lut, tmp_path / "t.label")
    back = load_lut(path)
    assert sorted(back.entries) == [1, 7, 300, 65535]
    for v, e in lut.entries.items():
        b = back.entry(v)
        assert _bytes(b.rgba[:3]) == _bytes(e.rgba[:3])
        assert b.rgba[3] == pytest.approx(e.rgba[3], abs=1e-6)
        assert b.visible == e.visible
    assert back.entry(7).name == "left kidney"
    assert back.entry(300).name == "cell 'A' ünïcode"  # double quotes cannot live inside the quotes


def test_itksnap_txt_by_explicit_format_is_detected_by_content(tmp_path):
    path = save_lut(_sample_lut(), tmp_path / "labels.txt", format="itksnap")
    text = path.read_text()
    assert detect_format(text) == "itksnap"
    assert load_lut(path).entry(7).name == "left kidney"


def test_reads_a_hand_written_slicer_table(tmp_path):
    p = tmp_path / "seg.ctbl"
    p.write_text("# Color table file C:/x/Segmentation-label_ColorTable.ctbl\n# 4 values\n"
                 "0 Background 0 0 0 0\n1 artery 216 101 79 255\n2 'bone' 241 214 145 255\n"
                 "3 connective_tissue 111 184 210\n4 (none) 0 0 0 0\n\n")
    lut = load_lut(p)
    assert sorted(lut.entries) == [1, 2, 3]
    assert lut.entry(2).name == "bone"                      # ticks trimmed, as Slicer does
    assert _bytes(lut.entry(1).rgba) == (216, 101, 79, 255)
    assert lut.entry(3).rgba[3] == 1.0                      # missing alpha: opaque


def test_reads_a_hand_written_itksnap_file(tmp_path):
    p = tmp_path / "snap.txt"
    p.write_text("################################################\n"
                 "# ITK-SnAP Label Description File\n"
                 "# IDX   -R-  -G-  -B-  -A--  VIS MSH  LABEL\n"
                 "################################################\n"
                 '    0     0    0    0        0  0  0    "Clear Label"\n'
                 '    1   255    0    0        1  1  1    "Label 1"\n'
                 '  256     0  255    0      0.5  0  1    "Right kidney"\n')
    lut = load_lut(p)
    assert sorted(lut.entries) == [1, 256]
    assert lut.entry(256).rgba == (0.0, 1.0, 0.0, 0.5)
    assert lut.entry(256).visible is False
    assert lut.entry(1).name == "Label 1"


# ---- saving -----------------------------------------------------------------------------------
def test_save_refuses_to_overwrite_unless_forced(tmp_path):
    p = tmp_path / "t.json"
    p.write_text("keep me")
    with pytest.raises(TagcastError, match="already exists"):
        save_lut(_sample_lut(), p)
    assert p.read_text() == "keep me"
    save_lut(_sample_lut(), p, force=True)
    assert load_lut(p).entry(300).name.startswith("cell")
    assert sorted(os.listdir(tmp_path)) == ["t.json"]       # no temporary file left behind


def test_failed_save_leaves_no_file(tmp_path):
    lut = LookupTable()
    lut.entries[-3] = LutEntry(-3, "negative", (1, 0, 0, 1))
    with pytest.raises(TagcastError, match="≥ 1"):
        save_lut(lut, tmp_path / "neg.ctbl")
    assert os.listdir(tmp_path) == []
    with pytest.raises(TagcastError, match="extension"):
        save_lut(_sample_lut(), tmp_path / "t.xyz")
    with pytest.raises(TagcastError, match="does not exist"):
        save_lut(_sample_lut(), tmp_path / "missing" / "t.json")
    assert os.listdir(tmp_path) == []


def test_negative_labels_survive_in_json(tmp_path):
    lut = LookupTable()
    lut.entries[-3] = LutEntry(-3, "negative", (1, 0, 0, 1))
    assert sorted(load_lut(save_lut(lut, tmp_path / "n.json")).entries) == [-3]


# ---- malformed files --------------------------------------------------------------------------
SLICER_HEAD = "# Color table file\n0 Background 0 0 0 0\n"
ITK_HEAD = "# ITK-SnAP Label Description File\n"
MALFORMED = [
    ("bad.ctbl", SLICER_HEAD + "1 liver 255 x 0 255\n", "line 3", "G must be a number"),
    ("bad.ctbl", SLICER_HEAD + "1 liver 256 0 0 255\n", "line 3", "0..255"),
    ("bad.ctbl", SLICER_HEAD + "1 liver -1 0 0 255\n", "line 3", "0..255"),
    ("bad.ctbl", SLICER_HEAD + "1 liver 1 2 3 4\n2 x 0 0 0 0\n1 again 5 5 5 5\n", "line 5", "already defined on line 3"),
    ("bad.ctbl", SLICER_HEAD + "1 liver 255 0\n", "line 3", "column"),
    ("bad.ctbl", SLICER_HEAD + "1 left lung 255 0 0 255 9\n", "line 3", "columns"),
    ("bad.ctbl", SLICER_HEAD + "1.5 liver 255 0 0 255\n", "line 3", "non-negative integer"),
    ("bad.ctbl", SLICER_HEAD + "1 liver nan 0 0 255\n", "line 3", "finite"),
    ("bad.ctbl", "# only a comment\n0 Background 0 0 0 0\n", None, "no colour entries"),
    ("bad.txt", ITK_HEAD + '1 255 0 0 1.5 1 1 "x"\n', "line 2", "[0, 1]"),
    ("bad.txt", ITK_HEAD + '1 255 0 0 1 2 1 "x"\n', "line 2", "VIS must be 0 or 1"),
    ("bad.txt", ITK_HEAD + '1 255 0 0 1 1 1 x\n', "line 2", "quoted label name"),
    ("bad.txt", ITK_HEAD + '1 300 0 0 1 1 1 "x"\n', "line 2", "0..255"),
    ("bad.txt", ITK_HEAD + '1 255 0 0 1 1 1 "a"\n\n1 0 0 0 1 1 1 "b"\n', "line 4", "already defined on line 2"),
    ("bad.txt", ITK_HEAD + '1 255 0 "x"\n', "line 2", "column"),
    ("bad.json", '{"format": "tagcast-lut", "objects": [\n {"label": 1, "rgba": [1, 0, 0]},\n'
                 ' {"label": 1, "rgba": [0, 1, 0]}\n]}', "line 3", "appears twice"),
    ("bad.json", '{"format": "tagcast-lut", "objects": [\n {"label": 1, "rgba": [1, 2, 0]}\n]}',
     "line 2", "colour"),
    ("bad.json", '{"format": "tagcast-lut", "objects": [\n {"label": 1, "rgba": [1, 0, 0]},\n]}',
     "line 3", "invalid JSON"),
    ("bad.json", '{"format": "something-else"}', None, "not a tagcast LUT"),
    ("bad.json", '{"format": "tagcast-lut", "objects": [{"label": "one", "rgba": [1, 0, 0]}]}',
     "line 1", "integer"),
    ("bad.json", '{"format": "tagcast-lut", "objects": [{"label": 2, "rgba": [1, 0, 0], "visible": "no"}]}',
     "line 1", "visible"),
]


@pytest.mark.parametrize("name,text,line,reason", MALFORMED)
def test_malformed_files_name_the_file_and_line(tmp_path, name, text, line, reason):
    p = tmp_path / name
    p.write_text(text)
    with pytest.raises(TagcastError) as info:
        load_lut(p)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(str(p))
    assert reason in msg
    if line:
        assert f": {line}:" in msg


@pytest.mark.parametrize("content,reason", [
    (b"", "empty"),
    (b"  \n\t\n", "empty"),
    (b"\x00\x01\x02binary\xff", "binary"),
    (b"1 liver 255 0 0 255\n\xff\xfe\xfd", "line 2: not UTF-8"),
    (b"1 liver \x1b[31m 0 0 255\n", "control characters"),
])
def test_empty_and_binary_files(tmp_path, content, reason):
    p = tmp_path / "junk.ctbl"
    p.write_bytes(content)
    with pytest.raises(TagcastError, match=reason) as info:
        load_lut(p)
    assert str(p) in str(info.value)


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(TagcastError, match="no such file"):
        load_lut(tmp_path / "nope.json")
    with pytest.raises(TagcastError, match="folder"):
        load_lut(tmp_path)


# ---- properties -------------------------------------------------------------------------------
_FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@_FUZZ
@given(text=st.text(alphabet=st.characters(codec="utf-8"), max_size=300),
       ext=st.sampled_from([".json", ".ctbl", ".txt", ".label"]))
def test_random_text_gives_a_table_or_a_clean_error(tmp_path, text, ext):
    p = tmp_path / f"fuzz{ext}"
    p.write_text(text, encoding="utf-8")
    try:
        lut = load_lut(p)
    except TagcastError as err:
        assert "\n" not in str(err) and str(p) in str(err)
    else:
        assert isinstance(lut, LookupTable) and lut.entries


@_FUZZ
@given(data=st.binary(max_size=300), ext=st.sampled_from([".json", ".ctbl", ".label"]))
def test_random_bytes_give_a_table_or_a_clean_error(tmp_path, data, ext):
    p = tmp_path / f"bytes{ext}"
    p.write_bytes(data)
    try:
        load_lut(p)
    except TagcastError as err:
        assert "\n" not in str(err) and str(p) in str(err)


_LINE = st.one_of(
    st.builds(lambda *f: " ".join(map(str, f)), st.integers(-2, 70000), st.sampled_from(["a", "'b'", "(none)", "x y"]),
              st.integers(-5, 300), st.integers(0, 255), st.integers(0, 255), st.integers(0, 256)),
    st.builds(lambda i, r, a, v, n: f'{i} {r} 0 0 {a} {v} 1 "{n}"', st.integers(-1, 70000), st.integers(0, 256),
              st.sampled_from(["0", "1", "0.5", "2", "x"]), st.sampled_from(["0", "1", "3"]), st.text(max_size=5)),
    st.sampled_from(["# comment", "", "{", "]}", '{"format": "tagcast-lut", "objects": []}']),
)


@_FUZZ
@given(lines=st.lists(_LINE, max_size=8))
def test_plausible_line_soup_gives_a_table_or_a_clean_error(tmp_path, lines):
    p = tmp_path / "soup.txt"
    p.write_text("\n".join(lines), encoding="utf-8")
    try:
        load_lut(p)
    except TagcastError as err:
        assert "\n" not in str(err) and str(p) in str(err)


_ENTRY = st.builds(
    lambda v, name, rgb, a, vis: LutEntry(v, name, (*[c / 255 for c in rgb], a / 255), vis),
    st.integers(1, 65535),
    st.text(alphabet="abcXYZ_-019()", min_size=1, max_size=12),
    st.tuples(*[st.integers(0, 255)] * 3), st.integers(0, 255), st.booleans())


@_FUZZ
@given(entries=st.lists(_ENTRY, min_size=1, max_size=20, unique_by=lambda e: e.value),
       fmt=st.sampled_from(["json", "slicer", "itksnap"]))
def test_round_trip_property(tmp_path, entries, fmt):
    lut = LookupTable(entries={e.value: e for e in entries})
    ext = {"json": ".json", "slicer": ".ctbl", "itksnap": ".label"}[fmt]
    back = load_lut(save_lut(lut, tmp_path / f"rt{ext}", force=True))
    assert sorted(back.entries) == sorted(lut.entries)
    for v, e in lut.entries.items():
        b = back.entry(v)
        assert b.name == e.name
        assert _bytes(b.rgba[:3]) == _bytes(e.rgba[:3])
        assert b.rgba[3] == pytest.approx(e.rgba[3], abs=0.5 / 255)
        if fmt != "slicer":
            assert b.visible == e.visible


def test_formatters_are_text_only_and_end_with_newline():
    for fmt in (format_slicer, format_itksnap):
        text = fmt(_sample_lut())
        assert text.endswith("\n") and "\x00" not in text


def test_a_mistyped_lut_argument_names_the_presets(tmp_path):
    # '--lut totalseq' said only "totalseq: no such file"
    from tagcast.model.lut_files import load_lut_arg

    with pytest.raises(TagcastError, match="no such LUT file or preset.*demo, figure17, totalseg") as info:
        load_lut_arg("totalseq")
    assert str(info.value).startswith("totalseq: ")
