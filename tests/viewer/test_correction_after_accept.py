"""A correction after Accept is grown against every object's model: on the shared real CT,
spleen and liver grown and accepted, then one liver correction dab — the spleen stays as
accepted (its voxels kept) and its seeds still count for the models, so the liver is as good as
a fresh Grow of every seed (before: the spleen's seeds were dropped and the liver leaked,
USERTEST 24 Dec: Dice 0.778 -> 0.691 against a fresh Grow's 0.741)."""

import numpy as np
from tagcast.segmentation import SeedGrower
from tagcast.viewer.editor import grow_preview, objects
from tagcast.viewer.editor import state as es

from benchmarks import interactive_bench as ib
from tests.viewer.test_live_regrow_exact import _inside, _stroke, ct  # noqa: F401 (fixture)
from tests.waiting import HANG_S

SPLEEN, LIVER = 1, 5      # TotalSegmentator's values in example_seg


def _grow(st):
    job = grow_preview.start(st)
    assert job.wait(HANG_S), "grow did not finish"
    assert grow_preview.poll(st), job.error
    return st.labels.original().copy()


def _dice(a, b):
    return 2.0 * np.count_nonzero(a & b) / max(np.count_nonzero(a) + np.count_nonzero(b), 1)


def test_a_correction_after_accept_is_as_good_as_a_fresh_grow(ct):
    st, truth = ct
    made = {}
    for name, value in (("spleen", SPLEEN), ("liver", LIVER)):
        made[value] = objects.create_object(st, name)
        for k in (2, 3, 4):
            _stroke(st, made[value], _inside(truth, value, k))
    far = np.argwhere(truth == 0)
    for k in range(9):                       # background dots spread over the unlabelled voxels
        _stroke(st, es.BACKGROUND_SEED, tuple(int(x) for x in far[(2 * k + 1) * len(far) // 18]))
    first = _grow(st)
    assert grow_preview.accept(st)
    spleen_voxels = first == made[SPLEEN]
    found = ib.corrective_disc(first, np.where(truth == LIVER, made[LIVER], 0), made[LIVER],
                               tuple(st.volume.spacing))
    (x, y, z), _, value = found              # the liver's largest error: a leak here (value 0)
    _stroke(st, made[LIVER] if value else es.BACKGROUND_SEED, (x, y, z))
    corrected = _grow(st)

    seeds, kw = grow_preview.grow_call(st)
    assert kw["model_only"] == (made[SPLEEN],)
    vol = st.volume
    fresh = SeedGrower(vol.data, spacing=tuple(vol.spacing)).grow(seeds,
                                                                  background=kw["background"])
    old_seeds, background, labels = grow_preview.grow_inputs(st)   # the spleen's seeds dropped
    old = SeedGrower(vol.data, spacing=tuple(vol.spacing)).grow(old_seeds, background=background,
                                                                labels=labels)
    np.testing.assert_array_equal(corrected == made[SPLEEN], spleen_voxels)  # kept as accepted
    liver = truth == LIVER
    new_d = _dice(corrected == made[LIVER], liver)
    fresh_d = _dice(fresh == made[LIVER], liver)
    old_d = _dice(old == made[LIVER], liver)
    print(f"liver Dice: grown {_dice(first == made[LIVER], liver):.3f}, after the correction "
          f"{new_d:.3f} (fresh Grow {fresh_d:.3f}, spleen seeds dropped {old_d:.3f})")
    assert new_d >= fresh_d - 0.01, (new_d, fresh_d)
    assert new_d > old_d + 0.02, (new_d, old_d)
