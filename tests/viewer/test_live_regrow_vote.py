"""Item 3 for the ``vote`` grow: with the Edit tab's method set to ``vote`` the live re-grow
after correction strokes (and after erasing seeds) ends in what a full ``vote`` Grow gives for
the same seeds, voxel for voxel, on the shared real CT — the vote is a function of its three
members' grows, and the exact follow-up replaces their continued fronts."""

import numpy as np
from tagcast.viewer.editor import grow_preview, seeds
from tagcast.viewer.editor import state as es
from tests.viewer.test_live_regrow_exact import (_erase_first_seeds_and_restroke, _fresh_grow,
                                                  _grown_organs, _inside, _settle, _stroke)
from tests.viewer.test_live_regrow_exact import ct  # noqa: F401 (the fixture)


def test_the_vote_live_regrow_ends_as_a_full_vote_grow(ct):  # noqa: F811
    st, truth = ct
    assert "vote" in grow_preview.methods()[0]          # the Edit tab's method list has it
    seeds.set_grow_method(st, "vote")                   # as choosing it there does
    organs = _grown_organs(st, truth, 3)
    assert es.editor(st).grower.method == "vote"
    for v in organs:                                    # corrections: live re-grows
        _stroke(st, int(v), _inside(truth, v, 6))
    _settle(st)
    want = _fresh_grow(st, "vote")
    assert np.array_equal(st.labels.original(), want)
    assert not np.array_equal(want, _fresh_grow(st))    # the vote changed something here
    _erase_first_seeds_and_restroke(st, truth, organs[0])
    assert np.array_equal(st.labels.original(), _fresh_grow(st, "vote"))
