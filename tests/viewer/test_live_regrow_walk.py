"""Item 3 for the ``adaptive-walk`` grow: with the Edit tab's method set to it, the live
re-grow after correction strokes (and after erasing seeds) ends in what a full ``adaptive-walk``
Grow gives for the same seeds, voxel for voxel, on the shared real CT — three organs seeded, so
the walk runs (and differs from the default's grow)."""

import numpy as np
from tagcast.viewer.editor import grow_preview, seeds
from tagcast.viewer.editor import state as es
from tests.viewer.test_live_regrow_exact import (_erase_first_seeds_and_restroke, _fresh_grow,
                                                  _grown_organs, _inside, _settle, _stroke)
from tests.viewer.test_live_regrow_exact import ct  # noqa: F401 (the fixture)


def test_the_walk_live_regrow_ends_as_a_full_grow(ct):  # noqa: F811
    st, truth = ct
    assert "adaptive-walk" in grow_preview.methods()[0]   # the Edit tab's method list has it
    seeds.set_grow_method(st, "adaptive-walk")            # as choosing it there does
    organs = _grown_organs(st, truth, 3)
    assert es.editor(st).grower.method == "adaptive-walk"
    _stroke(st, int(organs[0]), _inside(truth, organs[0], 6))   # a correction: a live re-grow
    _settle(st)
    want = _fresh_grow(st, "adaptive-walk")
    assert np.array_equal(st.labels.original(), want)
    assert not np.array_equal(want, _fresh_grow(st, "adaptive"))   # three organs: the walk moved voxels
    _erase_first_seeds_and_restroke(st, truth, organs[1])
    assert np.array_equal(st.labels.original(), _fresh_grow(st, "adaptive-walk"))
