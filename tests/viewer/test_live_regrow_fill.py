"""Item 3 for the ``adaptive-fill`` grow: with the Edit tab's method set to it, the live re-grow
after correction strokes (and after erasing seeds) ends in what a full ``adaptive-fill`` Grow
gives for the same seeds, voxel for voxel, on the shared real CT — three organs and background
dots seeded, so the walk runs and the rims are filled where growcut agrees."""

import numpy as np
from scipy import ndimage as ndi
from tagcast.viewer.editor import grow_preview, seeds
from tagcast.viewer.editor import state as es
from tests.viewer.test_live_regrow_exact import (_erase_first_seeds_and_restroke, _fresh_grow,
                                                  _grown_organs, _inside, _settle, _stroke)
from tests.viewer.test_live_regrow_exact import ct  # noqa: F401 (the fixture)


def _just_outside(truth, value):
    """A voxel two face steps outside organ ``value`` (a background dab at its rim)."""
    organ = truth == value
    ring = ndi.binary_dilation(organ, iterations=2) & ~ndi.binary_dilation(organ) & (truth == 0)
    return tuple(int(i) for i in np.argwhere(ring)[len(np.argwhere(ring)) // 2])


def test_the_fill_live_regrow_ends_as_a_full_grow(ct):  # noqa: F811
    st, truth = ct
    assert "adaptive-fill" in grow_preview.methods()[0]   # the Edit tab's method list has it
    seeds.set_grow_method(st, "adaptive-fill")            # as choosing it there does
    organs = _grown_organs(st, truth, 3)
    assert es.editor(st).grower.method == "adaptive-fill"
    for v in organs:                                      # corrections: live re-grows
        _stroke(st, int(v), _inside(truth, v, 6))
        _stroke(st, es.BACKGROUND_SEED, _just_outside(truth, v))
    _settle(st)
    want = _fresh_grow(st, "adaptive-fill")
    assert np.array_equal(st.labels.original(), want)
    assert not np.array_equal(want, _fresh_grow(st, "adaptive-walk"))   # the fill moved voxels
    _erase_first_seeds_and_restroke(st, truth, organs[0])
    assert np.array_equal(st.labels.original(), _fresh_grow(st, "adaptive-fill"))
