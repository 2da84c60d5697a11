"""Item 3 for the ``adaptive-lone`` grow: with the Edit tab's method set to it, the live
re-grow after correction strokes (and after erasing seeds) ends in what a full ``adaptive-lone``
Grow gives for the same seeds, voxel for voxel, on the shared real CT — with one organ seeded
(its 6-connected front) and after a second organ's strokes switch it to 26 neighbours."""

import numpy as np
from tagcast.viewer.editor import grow_preview, seeds
from tagcast.viewer.editor import state as es
from tests.viewer.test_live_regrow_exact import (_erase_first_seeds_and_restroke, _fresh_grow,
                                                  _grown_organs, _inside, _settle, _stroke)
from tests.viewer.test_live_regrow_exact import ct  # noqa: F401 (the fixture)


def test_the_lone_live_regrow_ends_as_a_full_grow_of_one_organ_then_two(ct):  # noqa: F811
    st, truth = ct
    assert "adaptive-lone" in grow_preview.methods()[0]   # the Edit tab's method list has it
    seeds.set_grow_method(st, "adaptive-lone")            # as choosing it there does
    organ, = _grown_organs(st, truth, 1)
    assert es.editor(st).grower.method == "adaptive-lone"
    _stroke(st, int(organ), _inside(truth, organ, 6))     # a correction: a live re-grow
    _settle(st)
    want = _fresh_grow(st, "adaptive-lone")
    assert np.array_equal(st.labels.original(), want)
    assert not np.array_equal(want, _fresh_grow(st))      # one organ: not the default's grow
    second = [v for v in np.unique(truth) if v and v != organ and (truth == v).sum() > 3000][0]
    for k in (2, 4):                                      # a second organ: 26 neighbours again
        _stroke(st, int(second), _inside(truth, second, k))
    _settle(st)
    both = _fresh_grow(st, "adaptive-lone")
    assert np.array_equal(st.labels.original(), both)
    assert np.array_equal(both, _fresh_grow(st))          # two organs: the default's grow
    _erase_first_seeds_and_restroke(st, truth, organ)
    assert np.array_equal(st.labels.original(), _fresh_grow(st, "adaptive-lone"))
