"""Corrections that always take: the live re-grow after a stroke ends in what a full Grow gives
for the same seeds, voxel for voxel — after added strokes and after erased seeds — on a crop of
the shared real CT (the quick continued front is replaced by the exact grow once no stroke
follows)."""

import numpy as np
import pytest
from tagcast.io import load_labels, load_volume
from tagcast.model.state import ViewerState
from tagcast.segmentation import SeedGrower
from tagcast.viewer.actions import scene
from tagcast.viewer.editor import grow_preview, seeds, tools
from tagcast.viewer.editor import state as es
from tagcast.viewer.editor.seeds import SeedsEffect
from tests.waiting import HANG_S


@pytest.fixture
def ct(totalseg_dir):
    vol = load_volume(str(totalseg_dir / "example_ct_sm.nii.gz"))
    truth = load_labels(str(totalseg_dir / "example_seg.nii.gz"), like=vol).original()
    st = ViewerState()
    scene.load_scene(st, vol)
    return st, truth


def _stroke(st, value, ijk):
    tools.set_tool(st, "seeds")
    seeds.set_seed_value(st, value)
    es.set_brush(st, radius_mm=3.0)
    tools.paint_stroke(st, [ijk], plane_axis=2)


def _settle(st):
    """Poll as the frame does until no grow is running or due."""
    effect = SeedsEffect()
    for _ in range(20):
        job = st.editor.job
        if job is not None and not job.wait(HANG_S):
            raise AssertionError("grow did not finish")
        effect.poll(st)
        job = st.editor.job
        if job.done and job.taken and not grow_preview.needs_exact_follow_up(st):
            return
    raise AssertionError("the live re-grow did not settle")


def _fresh_grow(st, method=None):
    """What a fresh Grow of the editor's seeds gives (``method``: the default's when None)."""
    seeds_in, background, labels = grow_preview.grow_inputs(st)
    vol = st.volume
    kw = {} if method is None else {"method": method}
    grower = SeedGrower(vol.data, spacing=tuple(vol.spacing), **kw)
    return grower.grow(seeds_in, background=background, labels=labels)


def _erase_first_seeds_and_restroke(st, truth, value):
    """Erase every seed of object ``value``, paint one new stroke inside it, settle."""
    ed = es.editor(st)
    ed.seeds[ed.seeds == value] = 0
    es.seeds_touched(ed, None)
    _stroke(st, int(value), _inside(truth, value, 3))
    _settle(st)


def _inside(truth, value, k):
    pts = np.argwhere(truth == value)
    return tuple(int(x) for x in pts[k * len(pts) // 7])


def _grown_organs(st, truth, count):
    """Two strokes in each of the first ``count`` organs of > 3000 voxels, four background dots,
    Grow, settled; the organs' values."""
    organs = [v for v in np.unique(truth) if v and (truth == v).sum() > 3000][:count]
    for v in organs:
        for k in (2, 4):
            _stroke(st, int(v), _inside(truth, v, k))
    for ijk in ((5, 5, 5), (115, 95, 25), (60, 5, 15), (5, 90, 10)):
        _stroke(st, es.BACKGROUND_SEED, ijk)
    grow_preview.start(st)
    _settle(st)
    return organs


def test_the_live_regrow_ends_as_a_full_grow_after_strokes_and_erasing(ct):
    st, truth = ct
    organs = _grown_organs(st, truth, 3)
    for v in organs:                                    # corrections: live re-grows
        _stroke(st, int(v), _inside(truth, v, 6))
    _settle(st)
    assert np.array_equal(st.labels.original(), _fresh_grow(st))
    _erase_first_seeds_and_restroke(st, truth, organs[0])
    assert np.array_equal(st.labels.original(), _fresh_grow(st))
