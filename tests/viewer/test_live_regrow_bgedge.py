"""Item 3 for the ``adaptive-bgedge`` grow: with the Edit tab's method set to it, the live
re-grow after correction strokes (a background dab on the organ's edge, an organ stroke) and
after erasing seeds ends in what a full ``adaptive-bgedge`` Grow gives for the same seeds, voxel
for voxel, on the shared real CT with one organ seeded (where its background strokes start at
their relief)."""

import numpy as np
from scipy import ndimage as ndi
from tagcast.viewer.editor import grow_preview, seeds
from tagcast.viewer.editor import state as es
from tests.viewer.test_live_regrow_exact import (_erase_first_seeds_and_restroke, _fresh_grow,
                                                  _grown_organs, _inside, _settle, _stroke)
from tests.viewer.test_live_regrow_exact import ct  # noqa: F401 (the fixture)


def _just_outside(truth, value):
    """A voxel of truth background touching the organ, on its middle axial slice."""
    organ = truth == value
    rim = ndi.binary_dilation(organ) & ~organ & (truth == 0)
    pts = np.argwhere(rim)
    return tuple(int(x) for x in pts[len(pts) // 2])


def test_the_bgedge_live_regrow_ends_as_a_full_grow(ct):  # noqa: F811
    st, truth = ct
    assert "adaptive-bgedge" in grow_preview.methods()[0]   # the Edit tab's method list has it
    seeds.set_grow_method(st, "adaptive-bgedge")            # as choosing it there does
    organ, = _grown_organs(st, truth, 1)
    assert es.editor(st).grower.method == "adaptive-bgedge"
    _stroke(st, es.BACKGROUND_SEED, _just_outside(truth, organ))   # a background dab at its edge
    _settle(st)
    assert np.array_equal(st.labels.original(), _fresh_grow(st, "adaptive-bgedge"))
    _stroke(st, int(organ), _inside(truth, organ, 6))       # an organ correction
    _settle(st)
    assert np.array_equal(st.labels.original(), _fresh_grow(st, "adaptive-bgedge"))
    _erase_first_seeds_and_restroke(st, truth, organ)
    assert np.array_equal(st.labels.original(), _fresh_grow(st, "adaptive-bgedge"))
