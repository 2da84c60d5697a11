"""benchmarks/grow_corrections: the per-round error split, the discs' components and the share
of them fixed, the model costs on the wrong voxels — counted against direct counts."""

import numpy as np

from benchmarks import grow_cases as gc
from benchmarks import grow_corrections as gco
from benchmarks import interactive_bench as ib
from tagcast.segmentation import SeedGrower


def test_the_error_split_counts_every_wrong_voxel_once():
    truth = np.zeros((4, 4, 4), np.int32)
    truth[:2] = 1
    truth[2:, :2] = 2
    pred = truth.copy()
    pred[0, 0, :3] = 0          # 3 object voxels given to the background
    pred[3, 3, :2] = 2          # 2 background voxels given to object 2
    pred[1, 1, :1] = 2          # 1 voxel of object 1 given to object 2
    assert gco.error_split(pred, truth) == (3, 2, 1)
    assert sum(gco.error_split(pred, truth)) == np.count_nonzero(pred != truth)


def test_nuclei_rims_go_to_the_background_against_their_own_models():
    case = gc.nuclei_case(n=32, count=8)
    rows = gco.analyse(case, rounds=1, log=lambda *a: None)
    assert [r["round"] for r in rows] == [0, 1]
    img, truth, spacing, occupied = case
    pred = SeedGrower(img, spacing=spacing, method="adaptive").grow(gc.draw_seeds(truth, occupied=occupied),
                                                background=ib.BG)
    assert rows[0]["split"] == gco.error_split(pred, truth)      # round 0 = a fresh grow
    true_cost, won_cost, share = rows[0]["costs"]
    assert true_cost > won_cost >= 0 and 0.5 < share <= 1.0      # the models hold the rims back
    r1 = rows[1]
    assert r1["discs"] and set(r1["discs"]) <= {"FN", "FP"}
    assert 0.0 < r1["fixed"] <= 1.0 and 0.0 <= r1["fixed_watershed"] <= 1.0


def test_fixed_share_is_the_right_voxels_of_the_components():
    truth = np.zeros((1, 4, 4), np.int32)
    truth[0, :2] = 1
    comp = np.zeros_like(truth, bool)
    comp[0, 0] = True                                            # 4 voxels of object 1
    out = truth.copy()
    out[0, 0, :1] = 0                                            # one of them still wrong
    assert gco.fixed_share(out, truth, [(1, comp, "FN")]) == 0.75
