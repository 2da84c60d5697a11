"""Item 3 for the ``adaptive-basin`` grow: with the Edit tab's method set to it, the live
re-grow after correction strokes (a background dab on the organ's edge, an organ stroke) and
after erasing seeds ends in what a full ``adaptive-basin`` Grow gives for the same seeds, voxel
for voxel, on the shared real CT with one organ seeded (where the walk's object, the Sobel
watershed's and the walk's without the background strokes all take part)."""

import numpy as np
from tagcast.viewer.editor import grow_preview, seeds
from tagcast.viewer.editor import state as es
from tests.viewer.test_live_regrow_bgedge import _just_outside
from tests.viewer.test_live_regrow_exact import (_erase_first_seeds_and_restroke, _fresh_grow,
                                                  _grown_organs, _inside, _settle, _stroke)
from tests.viewer.test_live_regrow_exact import ct  # noqa: F401 (the fixture)


def test_the_basin_live_regrow_ends_as_a_full_grow(ct):  # noqa: F811
    st, truth = ct
    assert "adaptive-basin" in grow_preview.methods()[0]   # the Edit tab's method list has it
    seeds.set_grow_method(st, "adaptive-basin")            # as choosing it there does
    organ, = _grown_organs(st, truth, 1)
    assert es.editor(st).grower.method == "adaptive-basin"
    _stroke(st, es.BACKGROUND_SEED, _just_outside(truth, organ))   # a background dab at its edge
    _settle(st)
    assert np.array_equal(st.labels.original(), _fresh_grow(st, "adaptive-basin"))
    _stroke(st, int(organ), _inside(truth, organ, 6))       # an organ correction
    _settle(st)
    assert np.array_equal(st.labels.original(), _fresh_grow(st, "adaptive-basin"))
    _erase_first_seeds_and_restroke(st, truth, organ)
    assert np.array_equal(st.labels.original(), _fresh_grow(st, "adaptive-basin"))
