"""Item 3 for the ``adaptive-agree`` grow: with the Edit tab's method set to it, the live
re-grow after a correction stroke (and after erasing seeds) ends in what a full
``adaptive-agree`` Grow gives for the same seeds, voxel for voxel, on the shared real CT — one
organ seeded, so its object is cut where the Sobel watershed does not give it the voxels."""

import numpy as np
from tagcast.viewer.editor import grow_preview, seeds
from tagcast.viewer.editor import state as es
from tests.viewer.test_live_regrow_exact import (_erase_first_seeds_and_restroke, _fresh_grow,
                                                  _grown_organs, _inside, _settle, _stroke)
from tests.viewer.test_live_regrow_exact import ct  # noqa: F401 (the fixture)


def test_the_agree_live_regrow_ends_as_a_full_grow(ct):  # noqa: F811
    st, truth = ct
    assert "adaptive-agree" in grow_preview.methods()[0]   # the Edit tab's method list has it
    seeds.set_grow_method(st, "adaptive-agree")            # as choosing it there does
    organs = _grown_organs(st, truth, 1)
    assert es.editor(st).grower.method == "adaptive-agree"
    _stroke(st, int(organs[0]), _inside(truth, organs[0], 6))   # a correction: a live re-grow
    _settle(st)
    want = _fresh_grow(st, "adaptive-agree")
    assert np.array_equal(st.labels.original(), want)
    assert not np.array_equal(want, _fresh_grow(st, "adaptive-walk"))   # the cut moved voxels
    _erase_first_seeds_and_restroke(st, truth, organs[0])
    assert np.array_equal(st.labels.original(), _fresh_grow(st, "adaptive-agree"))
