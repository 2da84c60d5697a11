"""Item 3 for the ``adaptive-tight`` grow: with the Edit tab's method set to it, the live
re-grow after correction strokes (and after erasing seeds) ends in what a full
``adaptive-tight`` Grow gives for the same seeds, voxel for voxel, on the shared real CT."""

import numpy as np
from tagcast.viewer.editor import grow_preview, seeds
from tagcast.viewer.editor import state as es
from tests.viewer.test_live_regrow_exact import (_erase_first_seeds_and_restroke, _fresh_grow,
                                                  _grown_organs, _inside, _settle, _stroke)
from tests.viewer.test_live_regrow_exact import ct  # noqa: F401 (the fixture)


def test_the_tight_live_regrow_ends_as_a_full_grow_after_strokes_and_erasing(ct):  # noqa: F811
    st, truth = ct
    assert "adaptive-tight" in grow_preview.methods()[0]   # the Edit tab's method list has it
    seeds.set_grow_method(st, "adaptive-tight")            # as choosing it there does
    first, second = _grown_organs(st, truth, 2)
    assert es.editor(st).grower.method == "adaptive-tight"
    for organ, k in ((first, 6), (second, 4)):             # corrections: live re-grows
        _stroke(st, int(organ), _inside(truth, organ, k))
    _settle(st)
    want = _fresh_grow(st, "adaptive-tight")
    assert np.array_equal(st.labels.original(), want)
    assert not np.array_equal(want, _fresh_grow(st))       # not the default's grow
    _erase_first_seeds_and_restroke(st, truth, first)
    assert np.array_equal(st.labels.original(), _fresh_grow(st, "adaptive-tight"))
