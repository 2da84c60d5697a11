"""Item 3 for the ``vote`` grow: with the Edit tab's method set to ``vote`` the live re-grow
after correction strokes (and after erasing seeds) ends in what a full ``vote`` Grow gives for
the same seeds, voxel for voxel, on the shared real CT — the vote is a function of its three
members' grows, and the exact follow-up replaces their continued fronts."""

import numpy as np
from tagcast.segmentation import SeedGrower
from tagcast.viewer.editor import grow_preview, seeds
from tagcast.viewer.editor import state as es
from tests.viewer.test_live_regrow_exact import _grown_organs, _inside, _settle, _stroke
from tests.viewer.test_live_regrow_exact import ct  # noqa: F401 (the fixture)


def _fresh_vote(st):
    seeds_in, background, labels = grow_preview.grow_inputs(st)
    vol = st.volume
    grower = SeedGrower(vol.data, spacing=tuple(vol.spacing), method="vote")
    return grower.grow(seeds_in, background=background, labels=labels)


def test_the_vote_live_regrow_ends_as_a_full_vote_grow(ct):  # noqa: F811
    st, truth = ct
    assert "vote" in grow_preview.methods()[0]          # the Edit tab's method list has it
    seeds.set_grow_method(st, "vote")                   # as choosing it there does
    organs = _grown_organs(st, truth, 3)
    assert es.editor(st).grower.method == "vote"
    for v in organs:                                    # corrections: live re-grows
        _stroke(st, int(v), _inside(truth, v, 6))
    _settle(st)
    want = _fresh_vote(st)
    assert np.array_equal(st.labels.original(), want)
    seeds_in, background, labels = grow_preview.grow_inputs(st)
    adaptive_only = SeedGrower(st.volume.data, spacing=tuple(st.volume.spacing)).grow(
        seeds_in, background=background, labels=labels)
    assert not np.array_equal(want, adaptive_only)      # the vote changed something here
    ed = es.editor(st)                                  # erase one object's first seeds
    ed.seeds[ed.seeds == organs[0]] = 0
    es.seeds_touched(ed, None)
    _stroke(st, int(organs[0]), _inside(truth, organs[0], 3))
    _settle(st)
    assert np.array_equal(st.labels.original(), _fresh_vote(st))
