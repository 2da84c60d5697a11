"""Item 3 for the ``auto`` grow: with the Edit tab's method set to ``auto`` the live re-grow
after correction strokes (and after erasing seeds) ends in what a full ``auto`` Grow gives for
the same seeds, voxel for voxel, on the shared real CT — the choice is a function of
the seeds, and the exact follow-up replaces a continued front."""

import numpy as np
from tagcast.segmentation import SeedGrower
from tagcast.viewer.editor import grow_preview
from tagcast.viewer.editor import state as es
from tests.viewer.test_live_regrow_exact import _grown_organs, _inside, _settle, _stroke
from tests.viewer.test_live_regrow_exact import ct  # noqa: F401 (the fixture)


def _fresh_auto(st):
    seeds_in, background, labels = grow_preview.grow_inputs(st)
    vol = st.volume
    grower = SeedGrower(vol.data, spacing=tuple(vol.spacing), method="auto")
    return grower.grow(seeds_in, background=background, labels=labels), grower


def test_the_auto_live_regrow_ends_as_a_full_auto_grow(ct):  # noqa: F811
    st, truth = ct
    es.editor(st).grow_method = "auto"
    organs = _grown_organs(st, truth, 3)
    assert es.editor(st).grower.method == "auto"
    for v in organs:                                    # corrections: live re-grows
        _stroke(st, int(v), _inside(truth, v, 6))
    _settle(st)
    want, fresh = _fresh_auto(st)
    assert np.array_equal(st.labels.original(), want)
    assert es.editor(st).grower._body.last_choice == fresh._body.last_choice
    ed = es.editor(st)                                  # erase one object's first seeds
    ed.seeds[ed.seeds == organs[0]] = 0
    es.seeds_touched(ed, None)
    _stroke(st, int(organs[0]), _inside(truth, organs[0], 3))
    _settle(st)
    assert np.array_equal(st.labels.original(), _fresh_auto(st)[0])
