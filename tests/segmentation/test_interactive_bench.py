"""The correction benchmark's protocol (benchmarks/interactive_bench.py) and the real-scan
loaders' label-preserving downsampling, on small arrays; the script itself on --quick."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from benchmarks import interactive_bench as ib  # noqa: E402
from benchmarks import real_scans  # noqa: E402


def test_corrective_disc_sits_at_the_deepest_point_of_the_largest_error_in_its_widest_slice():
    truth = np.zeros((30, 30, 6), np.int32)
    truth[5:25, 5:25, :] = 1
    pred = truth.copy()
    pred[10:20, 8:18, 2:5] = 0          # a big false-negative block, widest in slices 2–4
    pred[2, 2, 0] = 1                   # a one-voxel false positive: not the largest
    (x, y, z), seed_value, truth_value = ib.corrective_disc(pred, truth, 1, (1.0, 1.0, 1.0))
    assert 2 <= z <= 4 and (x, y) in {(14, 12), (15, 12), (14, 13), (15, 13)}
    assert seed_value == 1 and truth_value == 1
    seeds, added = ib.add_corrections(np.zeros_like(truth), pred, truth, [1], (1.0, 1.0, 1.0),
                                      ib._disc_offsets((1.0, 1.0, 1.0)))
    assert added == 1 and np.count_nonzero(seeds) == 29  # a 3 mm disc at 1 mm voxels
    assert np.all(truth[seeds > 0] == 1)


def test_false_positive_in_background_gets_a_background_disc():
    truth = np.zeros((20, 20, 4), np.int32)
    truth[2:8, 2:8, :] = 1
    pred = truth.copy()
    pred[10:18, 10:18, 1] = 1
    (x, y, z), seed_value, truth_value = ib.corrective_disc(pred, truth, 1, (3.0, 3.0, 3.0))
    assert z == 1 and seed_value == ib.BG and truth_value == 0


def test_protocol_counts_rounds_noc_and_never_changed_seeds():
    img, truth, spacing, occupied = ib.gc.touching_case(n=20)
    res = ib.run_protocol(ib.method_factories(["watershed"])["watershed"],
                          (img, truth, spacing, occupied), rounds=2, noc_cap=3)
    assert len(res["dice"]) >= 3 and res["seed_changes"] == 0
    assert res["noc"][0.9] is not None and res["noc"][0.9] <= 3


def test_protocol_rounds_chain_each_round_on_the_last_and_match_run_protocol():
    case = ib.gc.touching_case(n=20)
    _, truth, spacing, _ = case
    factory = ib.method_factories(["watershed"])["watershed"]
    steps = list(ib.protocol_rounds(factory, case, rounds=3, noc_cap=4, extend=False))
    assert [s.number for s in steps] == [0, 1, 2, 3] and steps[0].seeds_before is None
    offsets = ib._disc_offsets(spacing)
    for a, b in zip(steps, steps[1:]):
        assert b.seeds_before is a.seeds and b.pred_before is a.pred
        want, added = ib.add_corrections(a.seeds, a.pred, truth, a.ids, spacing, offsets)
        assert b.added == added and np.array_equal(b.seeds, want)
        assert np.count_nonzero(b.fresh) == np.count_nonzero(want != a.seeds)
        assert np.array_equal(b.per_object, ib.dice_per_object(b.pred, truth, b.ids))
    res = ib.run_protocol(factory, case, rounds=3, noc_cap=4, extend=False)
    assert res["dice"] == [round(s.dice, 4) for s in steps]


def test_a_round_with_nothing_to_correct_grows_nothing_and_keeps_the_seeds():
    case = ib.gc.touching_case(n=16)
    truth = case[1]
    grown = []

    def factory(img, spacing):
        def grow(seeds):
            grown.append(seeds)
            return truth if len(grown) > 1 else np.zeros_like(truth)   # round 1 gets it right
        return grow

    steps = list(ib.protocol_rounds(factory, case, rounds=3, noc_cap=10))
    assert len(grown) == 2 and [s.added > 0 for s in steps] == [False, True, False, False]
    assert steps[3].seeds is steps[2].seeds and steps[3].cpu_s is None and steps[3].dice == 1.0


def test_load_cases_asks_every_groups_loader_and_keeps_the_lists_order(monkeypatch):
    # the studies' three copies of this loader had drifted (one stopped at group 8, two at 9)
    asked = []
    for name in [n for n in dir(ib) if n.endswith("_held_out_cases")]:
        monkeypatch.setattr(ib, name, lambda quick, names, report, name=name: (
            asked.append(name) or ({}, {})))
    wanted = ["synthetic: MR bias field", "no such case", "synthetic: touching equal mean"]
    got = ib.load_cases(wanted, quick=True)
    assert sorted(asked) == sorted(n for n in dir(ib) if n.endswith("_held_out_cases"))
    assert len(asked) >= 9
    assert list(got) == ["synthetic: MR bias field", "synthetic: touching equal mean"]
    tuning, _, _ = ib.cases(True, wanted, report=lambda *a: None)
    for k, case in got.items():
        assert all(np.array_equal(a, b) for a, b in zip(case, tuning[k]))


def test_downsample_keeps_labels_by_majority():
    img = np.arange(4 * 4 * 2, dtype=np.float32).reshape(4, 4, 2)
    lab = np.zeros((4, 4, 2), np.int32)
    lab[:2, :2, :] = 7
    lab[0, 0, 0] = 3                   # outvoted in its block
    out_img, out_lab = real_scans.downsample(img, lab, (2, 2, 2))
    assert out_lab.shape == (2, 2, 1) and out_lab[0, 0, 0] == 7 and set(np.unique(out_lab)) == {0, 7}
    assert out_img[0, 0, 0] == pytest.approx(img[:2, :2, :].mean())


def test_unavailable_package_is_a_clear_skip(tmp_path, monkeypatch):
    monkeypatch.setattr(real_scans, "CACHE", tmp_path)
    monkeypatch.setattr(real_scans, "PYRADIOMICS", "no-such-package-tagcast==0.0.1")
    messages = []
    assert real_scans.load(["lung CT lesion"], report=messages.append) == {}
    assert messages and messages[0].startswith("(skipped lung CT lesion: pip download")


@pytest.mark.slow  # a benchmark script: CI's lower-bound step runs the fast tests only
def test_interactive_bench_quick_prints_both_tables(tmp_path):
    out = subprocess.run([sys.executable, "-m", "benchmarks.interactive_bench", "--quick",
                          "--json", str(tmp_path / "i.json")], capture_output=True, text=True,
                         timeout=600, cwd=REPO, check=False)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "### Tuning subset" in out.stdout and "### Held-out cases" in out.stdout
    figures = json.loads((tmp_path / "i.json").read_text())
    assert "synthetic: voronoi cells A" in figures["held_out"]
    row = figures["tuning"]["synthetic: lesion in organ"]
    assert {"watershed", "FastGrowCut", "random walker"} <= set(row)
    assert all(len(r["dice"]) >= 3 for r in row.values())
    assert set(figures["timing"]) >= {"watershed", "FastGrowCut"}


def test_random_walker_peer_returns_the_seed_values_not_skimage_indices():
    img, truth, spacing, occupied = ib.gc.lesion_case(n=20)
    seeds = ib.gc.draw_seeds(truth, occupied=occupied) * 3     # values 3, 6 (and 765 → not BG)
    seeds[seeds == 3 * ib.BG] = ib.BG
    out = ib.method_factories(["random walker"])["random walker"](img, spacing)(seeds)
    assert set(np.unique(out)) <= {0, 3, 6} and ib._seed_changes(out, seeds) == 0


def test_the_fastgrowcut_peer_grows_seeds_on_the_volume_faces():
    """itk-growcut's FastGrowCut leaves a seed on a face of the volume to itself; the benchmark
    pads its input by one voxel so the protocol's face seeds (background dots on slice 0,
    discs at an error's widest slice) count for the peer as for every other method."""
    pytest.importorskip("itk")
    rng = np.random.default_rng(0)
    img = (10 + rng.normal(0, 1, (16, 16, 16))).astype(np.float32)
    seeds = np.zeros(img.shape, np.int32)
    seeds[3, 3, 3], seeds[12, 12, 0] = 1, 2                  # seed 2 on the face x = 0
    grown = {pad: ib._fastgrowcut(img, (1.0, 1.0, 1.0), pad=pad)(seeds) for pad in (0, 1)}
    assert (grown[0] == 2).sum() == 1                        # the library's behaviour, unpadded
    assert grown[1].shape == img.shape and (grown[1] == 2).sum() > img.size // 4
    assert grown[1][3, 3, 3] == 1 and grown[1][12, 12, 0] == 2
    assert ib.method_factories(["FastGrowCut"])["FastGrowCut"] is ib._fastgrowcut
    assert ib.FASTGROWCUT_PAD == 1


def test_a_method_with_another_neighbourhood_and_the_exact_regrow():
    img, truth, spacing, occupied = ib.gc.lesion_case(n=20)
    seeds = ib.gc.draw_seeds(truth, occupied=occupied)
    made = ib.method_factories(["adaptive@6", "adaptive", "watershed"])
    assert list(made) == ["adaptive@6", "adaptive", "watershed"]
    six, default = made["adaptive@6"](img, spacing), made["adaptive"](img, spacing)
    a, b = six(seeds), default(seeds)
    assert not np.array_equal(a, b)                    # 6 vs the default's 26 neighbours
    np.testing.assert_array_equal(six.exact(seeds), a)  # a full flood: the same labels again
    with pytest.raises(SystemExit, match="unknown method"):
        ib.method_factories(["adaptive@7"])


def test_every_method_named_on_the_command_line_is_timed(tmp_path):
    # a candidate named in --methods was left out of the timing row unless written "name@26"
    out = subprocess.run([sys.executable, "-m", "benchmarks.interactive_bench", "--quick",
                          "--cases", "synthetic: lesion in organ", "--methods",
                          "watershed,growcut", "--timing", "12", "--json",
                          str(tmp_path / "t.json")], capture_output=True, text=True,
                         timeout=600, cwd=REPO, check=False)
    assert out.returncode == 0, out.stderr[-2000:]
    timed = json.loads((tmp_path / "t.json").read_text())["timing"]
    assert set(timed) == {"growcut", "watershed"}
    assert "| growcut |" in out.stdout.split("First grow and re-grow")[1]


def test_every_timed_first_grow_waits_for_the_process_to_go_quiet(monkeypatch):
    # the random walker's BLAS threads spun on and were charged to the next method's first grow
    order = []
    monkeypatch.setattr(ib.cpu_settle, "settle", lambda: order.append("settle"))
    real = ib.method_factories(["watershed"])["watershed"]

    def factory(img, spacing):
        order.append("first grow")
        return real(img, spacing)

    ib.run_protocol(factory, ib.gc.touching_case(n=16), rounds=1, noc_cap=1)
    assert order == ["settle", "first grow"]
    order.clear()
    ib.timing(12, {"watershed": factory})
    assert order[-2:] == ["settle", "first grow"] and order.count("settle") == 1   # the timed one
