"""Item 3 for the ``adaptive-selftrain`` grow: with the Edit tab's method set to it, the live
re-grow after correction strokes (and after erasing seeds) ends in what a full
``adaptive-selftrain`` Grow gives for the same seeds, voxel for voxel, on the shared real CT with
two organs seeded (where its second pass runs)."""

import numpy as np
from tagcast.viewer.editor import grow_preview, seeds
from tagcast.viewer.editor import state as es
from tests.viewer.test_live_regrow_exact import (_erase_first_seeds_and_restroke, _fresh_grow,
                                                  _grown_organs, _inside, _settle, _stroke)
from tests.viewer.test_live_regrow_exact import ct  # noqa: F401 (the fixture)


def test_the_selftrain_live_regrow_ends_as_a_full_grow(ct):  # noqa: F811
    st, truth = ct
    assert "adaptive-selftrain" in grow_preview.methods()[0]   # the Edit tab's list has it
    seeds.set_grow_method(st, "adaptive-selftrain")            # as choosing it there does
    first, second = _grown_organs(st, truth, 2)
    assert es.editor(st).grower.method == "adaptive-selftrain"
    for organ in (first, second):                              # corrections: live re-grows
        _stroke(st, int(organ), _inside(truth, organ, 6))
    _settle(st)
    assert np.array_equal(st.labels.original(), _fresh_grow(st, "adaptive-selftrain"))
    assert es.editor(st).grower._body.last_limit is not None   # the second pass ran
    _erase_first_seeds_and_restroke(st, truth, first)
    assert np.array_equal(st.labels.original(), _fresh_grow(st, "adaptive-selftrain"))
