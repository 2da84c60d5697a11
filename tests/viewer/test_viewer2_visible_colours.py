"""Every colour the one colour rule offers stands out from the viewer's background: a WCAG 2.1
contrast ratio of at least 3:1 (SC 1.4.11, graphical objects).  Before, a new user's sixth New
object on the black background came out Kelly's reddish brown 882D17 (2.43:1) and the ninth his
olive green 2B3D26 (1.80:1), which note10 found hard to see; the rule's farthest-ΔE00 test alone
let them through (the olive is ΔE00 21 from black)."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.model.distinct_colour import (KELLY, MIN_CONTRAST, PALETTE, contrast_ratio,
                                           delta_e00, new_row_colours, srgb_to_lab,
                                           visible_palette)
from tagcast.model.lut import LookupTable, default_colour
from tagcast.viewer.editor import objects

from tests.viewer.test_seeds_on_accepted_objects import state  # noqa: F401

DARK = {"882D17", "654522", "2B3D26"}      # Kelly's three below 3:1 on black


def _hex(rgba) -> str:
    return "%02X%02X%02X" % tuple(round(c * 255) for c in rgba[:3])


def test_the_wcag_ratio_is_the_standards_own():
    # WCAG's extremes and one published pair: white on black 21:1, #767676 on white 4.54:1
    assert contrast_ratio(np.ones(3), np.zeros(3)) == pytest.approx(21.0)
    assert contrast_ratio(np.full(3, 0x76 / 255), np.ones(3)) == pytest.approx(4.54, abs=0.01)


def test_kellys_dark_three_are_the_ones_below_the_threshold_on_black():
    ratios = dict(zip(KELLY, contrast_ratio(PALETTE, np.zeros(3)).tolist()))
    assert {h for h, r in ratios.items() if r < MIN_CONTRAST} == DARK
    assert {_hex(c) for c in visible_palette((0, 0, 0))} == set(KELLY) - DARK


def test_sixteen_new_objects_on_the_viewers_background_all_stand_out(state):  # noqa: F811
    """A new user's New object × 16 on a scan opened without labels: each row's colour (the
    Objects tab's swatch, the views' colour) is >= 3:1 against the 3D view's background, and
    the 16 are Kelly's 16 visible ones, each once."""
    background = state.settings.background[:3]
    made = [objects.create_object(state, f"organ {n}") for n in range(16)]
    colours = [state.entry(v).rgba for v in made]
    ratios = contrast_ratio(np.array([c[:3] for c in colours]), np.array(background))
    assert ratios.min() >= MIN_CONTRAST, dict(zip(map(_hex, colours), ratios.round(2)))
    assert {_hex(c) for c in colours} == set(KELLY) - DARK
    lab = srgb_to_lab(np.array([c[:3] for c in colours]))
    gaps = delta_e00(lab[:, None], lab[None])[~np.eye(16, dtype=bool)]
    assert gaps.min() > 10.0          # still told apart from each other (USED_UP_DE00)


def test_a_light_background_drops_the_yellows_instead():
    lut = LookupTable.for_values([1])
    got = new_row_colours(lut, range(1, 8), background=(1.0, 1.0, 1.0))
    assert all(contrast_ratio(np.array(c[:3]), np.ones(3)) >= MIN_CONTRAST for c in got.values())
    assert "F3C300" not in {_hex(c) for c in got.values()}     # Kelly's yellow, 1.66:1 on white


def test_the_used_up_fallback_stands_out_on_black_too():
    """After the palette, rows take their value's golden-angle colour: >= 3:1 on black too."""
    ratios = [float(contrast_ratio(np.array(default_colour(v)[:3]), np.zeros(3)))
              for v in range(1, 2000)]
    assert min(ratios) >= MIN_CONTRAST
