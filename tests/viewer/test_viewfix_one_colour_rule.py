"""One colour rule for every row tagcast adds beside others: the viewer's New object, the colour
the views and the Objects tab give a value before its row is stored (``ViewerState.entry``,
``LookupTable.rgba_array``), and the CLI's rows for values a table does not name (``tagcast
islands``' pieces, a ``--lut`` that lacks a value).  Before, only New object took Kelly's
colour farthest (CIEDE2000) from the objects shown (9464577); the others kept the golden-angle
colour of the value, which can all but repeat another object's (note9, 'Noticed and left
alone')."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
from tagcast.cli.main import main
from tagcast.io import load_labels
from tagcast.model.distinct_colour import delta_e00, new_row_colours, srgb_to_lab
from tagcast.model.labels import labels_from_array
from tagcast.model.lut import LookupTable, default_colour
from tagcast.model.scene import scene_lut
from tagcast.model.state import ViewerState
from tagcast.viewer.actions import scene
from tagcast.viewer.editor import objects

from tests.cli.test_islands_relabel_cli import _labels, _nifti
from tests.viewer.test_actions import synthetic_scene

#: as tests/viewer/test_walk9_new_object_colour.py: the walk's "hard to tell apart" was 9.0
THRESHOLD = 20.0


def _de(c1, c2) -> float:
    return float(delta_e00(srgb_to_lab(np.array(c1[:3])), srgb_to_lab(np.array(c2[:3]))))


def _golden_five():
    """Objects 1..5 in their golden-angle colours (a file without colours), value 7 rowless."""
    return LookupTable.for_values(range(1, 6))


def _labels_with(values, shape):
    lab = np.zeros(shape, np.uint8)
    for n, v in enumerate(values):
        lab[2 + 6 * n: 6 + 6 * n, 4:12, 4:12] = v
    return lab


def test_a_rowless_value_has_one_colour_in_the_views_the_table_and_the_cli():
    vol = synthetic_scene()[0]
    lab = labels_from_array(_labels_with([1, 2, 3, 4, 5, 7], vol.data.shape[:3]),
                            affine=vol.affine, spacing=vol.spacing)
    st = ViewerState()
    scene.load_scene(st, vol, lab, _golden_five())
    st.lut.entries.pop(7, None)                        # a row not stored yet
    expect = new_row_colours(_golden_five(), [1, 2, 3, 4, 5, 7])[7]
    assert st.entry(7).rgba == expect                  # the Objects tab's row
    at = list(lab.values).index(7)
    assert np.allclose(st.lut.rgba_array(lab.values)[at], expect)    # the views' colour
    assert scene_lut(lab, _golden_five()).entries[7].rgba == expect  # the CLI/API table
    assert expect != default_colour(7)
    for v in range(1, 6):                              # told apart from every object
        assert _de(expect, default_colour(v)) >= THRESHOLD, (v, _de(expect, default_colour(v)))


def test_new_object_takes_the_colour_its_row_was_shown_in():
    vol = synthetic_scene()[0]
    lab = labels_from_array(_labels_with([1, 2, 3, 4, 5], vol.data.shape[:3]),
                            affine=vol.affine, spacing=vol.spacing)
    st = ViewerState()
    scene.load_scene(st, vol, lab, _golden_five())
    shown = st.entry(6).rgba                           # before it exists
    assert objects.create_object(st, "stomach") == 6
    assert st.entry(6).rgba == shown == new_row_colours(_golden_five(), range(1, 7))[6]


def test_islands_pieces_in_the_cli_take_the_new_row_colour(tmp_path):
    src = _nifti(tmp_path / "lab.nii.gz", _labels())            # objects 5 and 9, no colours
    out = tmp_path / "out.seg.nrrd"
    assert main(["islands", str(src), "-o", str(out), "--min-voxels", "2",
                 "--connectivity", "6"]) == 0
    lut = load_labels(str(out)).metadata["lut"]
    for v in (5, 9):                                   # a file's own rows: as before
        assert np.allclose(lut.entries[v].rgba[:3], default_colour(v)[:3], atol=1 / 255)
    expect = new_row_colours(LookupTable.for_values([5, 9]), [5, 9, 10])[10]
    assert np.allclose(lut.entries[10].rgba[:3], expect[:3], atol=1 / 255), lut.entries[10].rgba
    assert lut.entries[10].name == "label 5 piece 2"


def test_the_palette_used_up_falls_back_to_the_values_own_colour():
    lut = LookupTable.for_values([1])
    values = list(range(1, 40))
    got = new_row_colours(lut, values)
    assert len(got) == 38
    assert len({got[v] for v in values[1:17]}) == 16           # Kelly's 16 seen on black, once
    later = [got[v] for v in values[25:]]
    assert all(c == default_colour(v) for c, v in zip(later, values[25:]))   # then by value
