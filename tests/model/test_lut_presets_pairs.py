"""TotalSegmentator preset: paired structures (left/right) get colours one tells apart."""

import numpy as np

from tagcast.model.lut_presets import totalseg_lut, totalseg_names


def _pairs():
    names = totalseg_names()
    by_name = {n: v for v, n in names.items()}
    for name, v in by_name.items():
        if "left" in name.split("_"):
            other = "_".join("right" if p == "left" else p for p in name.split("_"))
            if other in by_name:
                yield name, v, by_name[other]


def test_every_left_right_pair_differs_visibly_and_keeps_its_opacity():
    lut = totalseg_lut()
    pairs = list(_pairs())
    assert len(pairs) >= 20                          # kidneys, adrenals, lungs, ribs, femurs, ...
    for name, left, right in pairs:
        a, b = np.array(lut.entry(left).rgba), np.array(lut.entry(right).rgba)
        # at least 40/255 apart in RGB (the kidneys were 12/255 apart before)
        assert np.linalg.norm(a[:3] - b[:3]) * 255 >= 40, name
        assert a[3] == b[3], name                   # same family, same opacity


def test_kidneys_stay_kidney_coloured():
    lut = totalseg_lut([2, 3])
    for v in (2, 3):
        r, g, b, _ = lut.entry(v).rgba
        assert r > g > b                            # still an orange-brown
