"""``python3 -m benchmarks.targets_table``: issue 18's targets counted from interactive_bench's
JSON — a small hand-made fixture whose counts are worked out by hand in the comments."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from benchmarks import targets_table as tt  # noqa: E402
from tests.waiting import HANG_S  # noqa: E402


def _res(dice, *, seeds=0, first=1.0, voxels=1_000_000):
    drops = sum(1 for a, b in zip(dice, dice[1:]) if b < a - 1e-9)
    return {"dice": dice, "seed_changes": seeds, "drops": drops, "first_cpu_s": first,
            "regrow_cpu_s": 0.01, "objects": 2, "voxels": voxels, "noc": {}}


def _ramp(r0, r5):
    """Dice over rounds 0…5 rising evenly from r0 to r5."""
    return [round(r0 + (r5 - r0) * k / 5, 4) for k in range(6)]


# Two groups, four cases.  Best peer per case after 5 rounds / at round 0:
#   CT:       adaptive 0.70 → 0.84; random walker 0.62 → 0.85, watershed 0.65 → 0.80: best 5 RW,
#             best 0 watershed → +0.03: no; −0.02: yes; round 0: yes; ≥ 0.88: no; 10 rounds 0.861
#   lesion:   adaptive 0.915 → 0.95, watershed 0.93 → 0.94 (no random walker: a big volume) →
#             +0.03: no; −0.02: yes; round 0: no (−0.02 tolerance: yes); a seed changed label
#   atlas A:  adaptive 0.50 → 0.60 (one drop), random walker 0.55 → 0.70 → all no
#   atlas B:  adaptive 0.60 → 0.75, random walker 0.58 → 0.70 → +0.05: yes; round 0: yes
TUNING = {
    "shared CT organs": {
        "adaptive": _res(_ramp(0.70, 0.84) + [0.845, 0.85, 0.86, 0.86, 0.861], first=0.9),
        "growcut": _res(_ramp(0.55, 0.86), first=0.2),
        "watershed": _res(_ramp(0.65, 0.80), first=0.3),
        "FastGrowCut": _res(_ramp(0.60, 0.78), first=5.0),
        "random walker": _res(_ramp(0.62, 0.85), first=50.0)},
    "synthetic: lesion in organ": {
        "adaptive": _res(_ramp(0.915, 0.95), seeds=1, first=0.05, voxels=110_592),
        "watershed": _res(_ramp(0.93, 0.94), first=0.01, voxels=110_592),
        "FastGrowCut": _res(_ramp(0.80, 0.90), first=0.04, voxels=110_592)},
}
HELD_OUT_6 = {
    "atlas A": {
        "adaptive": _res([0.50, 0.56, 0.55, 0.58, 0.59, 0.60], first=2.0),
        "watershed": _res(_ramp(0.45, 0.55)),
        "FastGrowCut": _res(_ramp(0.46, 0.58), first=1.5),
        "random walker": _res(_ramp(0.55, 0.70))},
    "atlas B": {
        "adaptive": _res(_ramp(0.60, 0.75)),
        "watershed": _res(_ramp(0.40, 0.60)),
        "FastGrowCut": _res(_ramp(0.50, 0.62)),
        "random walker": _res(_ramp(0.58, 0.70))},
}
TIMING = {"adaptive": {"first_cpu_s": 21.0, "regrow_cpu_s": 0.2, "exact_regrow_cpu_s": 20.5},
          "watershed": {"first_cpu_s": 19.0, "regrow_cpu_s": 17.0},
          "FastGrowCut": {"first_cpu_s": 97.0, "regrow_cpu_s": 97.0}}


def _bench_json(path, groups, timing=None):
    data = {"rounds": 5, "tuning": {}, "held_out": {}, "means": {}, "timing": timing or {},
            "provenance": {}}
    data.update(groups)
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def _run(*args, cwd=REPO):
    return subprocess.run([sys.executable, "-m", "benchmarks.targets_table", *map(str, args)],
                          cwd=cwd, capture_output=True, text=True, timeout=HANG_S)


def _row(stdout, name):
    return next(ln for ln in stdout.splitlines() if ln.startswith(f"| {name} |"))


def test_every_target_counted_per_case_and_per_group(tmp_path):
    f = _bench_json(tmp_path / "all.json", {"tuning": TUNING, "held_out_6": HELD_OUT_6}, TIMING)
    out = _run(f, "--json", tmp_path / "t.json")
    assert out.returncode == 0, out.stderr
    # the user's table: met in all, then per group (tuning, held-out-6), then the misses
    assert _row(out.stdout, "issue: after 5 rounds ≥ best peer + 0.03") == (
        "| issue: after 5 rounds ≥ best peer + 0.03 | **1 of 4** | 0/2 | 1/2 | "
        "shared CT organs, synthetic: lesion in organ, atlas A |")
    assert "| **2 of 4** | 1/2 | 1/2 |" in _row(out.stdout, "issue: round 0 ≥ best peer")
    assert "| **0 of 1** | 0/1 | — |" in _row(
        out.stdout, "issue: ≥ 0.88 on the shared CT organs after 5 rounds")
    assert "| **1 of 1** |" in _row(
        out.stdout, "proposed: ≥ 0.85 on the shared CT organs after 10 rounds")
    assert "| **3 of 4** | 2/2 | 1/2 | atlas A |" in _row(
        out.stdout, "proposed: after 5 rounds ≥ best peer − 0.02")
    assert "| **3 of 4** | 2/2 | 1/2 | atlas A |" in _row(
        out.stdout, "proposed: round 0 ≥ best peer (− 0.02 where it is ≥ 0.92)")
    assert "| **3 of 4** | 1/2 | 2/2 | synthetic: lesion in organ |" in _row(
        out.stdout, "issue: a seed voxel never changes label")
    assert "| **3 of 4** | 2/2 | 1/2 | atlas A |" in _row(
        out.stdout, "issue: no round lowers the mean Dice (every round run)")
    # FastGrowCut slower than adaptive on CT (5.0 vs 0.9) and lesion (0.04 vs 0.05: slower by
    # 0.01 s, under the 0.2 M voxels tolerance), atlas A (1.5 vs 2.0: slower), atlas B tie
    assert "| **2 of 4** |" in _row(
        out.stdout, "issue: first grow no slower than FastGrowCut (one cold grow per case)")
    assert "| **3 of 4** |" in _row(
        out.stdout, "proposed: no slower than FastGrowCut at ≥ 0.2 M voxels, ≤ it + 0.02 s below")
    # the 256³ row: 21.0 / 19.0 = 1.11× the watershed, the exact re-grow 0.976× a first grow
    assert "**yes**: 21.00 vs 19.00 s: 1.11×" in _row(
        out.stdout, "issue: first grow at the timing edge ≤ 2× the watershed's CPU")
    assert "**no**: 20.500 s: 0.976×" in _row(
        out.stdout, "issue: the exact re-grow that replaces it ≤ 0.3× a first grow")
    rep = json.loads((tmp_path / "t.json").read_text())
    assert [c["case"] for c in rep["cases"]] == [*TUNING, *HELD_OUT_6]
    assert rep["targets"]["issue: round 0 ≥ best peer"]["missed"] == [
        "synthetic: lesion in organ", "atlas A"]


def test_group_means_compare_each_peer_on_the_cases_it_ran(tmp_path):
    runs = tt.read_runs([_bench_json(tmp_path / "a.json",
                                     {"tuning": TUNING, "held_out_6": HELD_OUT_6})])
    means = tt.group_means(runs, tt.case_rows(runs))
    # tuning: adaptive 0.895 over both; the watershed 0.87 (+0.025) has the higher mean, but the
    # random walker ran on the CT only (0.85 against adaptive's 0.84 there): it is the peer
    # adaptive fares worst against
    t = means["tuning"]
    assert (t["ours_rR"], t["peers"]["watershed"]["peer_rR"]) == (0.895, 0.87)
    assert t["peers"]["random walker"]["cases"] == 1
    assert (t["best_single_peer"], t["margin_rR"]) == ("random walker", -0.01)
    h = means["held-out-6"]
    assert (h["best_single_peer"], h["margin_rR"]) == ("random walker", -0.025)
    a = means["all"]
    assert (a["cases"], a["ours_rR"], a["peers"]["random walker"]["cases"]) == (4, 0.785, 3)
    assert (a["best_single_peer"], a["margin_rR"]) == ("random walker", -0.02)
    verdicts = tt.report(runs)["group_targets"][
        "proposed: group mean after 5 rounds ≥ best single peer + 0.03"]
    assert verdicts == {"tuning": False, "held-out-6": False, "all": False}


def test_a_judged_group_from_a_second_file_adds_its_rows(tmp_path):
    a = _bench_json(tmp_path / "a.json", {"tuning": TUNING, "held_out_6": HELD_OUT_6})
    b = _bench_json(tmp_path / "judge7.json", {"held_out_7": {"fresh C": {
        "adaptive": _res(_ramp(0.70, 0.90)), "watershed": _res(_ramp(0.60, 0.80)),
        "FastGrowCut": _res(_ramp(0.65, 0.85))}}})
    out = _run(a, b)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("Targets of issue 18 over 5 cases (tuning, held-out-6, "
                                 "held-out-7)")
    assert "| **2 of 5** | 0/2 | 1/2 | 1/1 |" in _row(
        out.stdout, "issue: after 5 rounds ≥ best peer + 0.03")
    assert _row(out.stdout, "held-out-7").startswith(
        "| held-out-7 | fresh C | 0.700 → 0.900 | 0.650 (FastGrowCut) | 0.850 (FastGrowCut) | "
        "+0.050 | +0.050 |")


def test_bad_input_is_one_line_and_exit_2(tmp_path):
    a = _bench_json(tmp_path / "a.json", {"tuning": TUNING})
    changed = json.loads(json.dumps(TUNING))
    changed["shared CT organs"]["watershed"]["dice"][5] = 0.81
    b = _bench_json(tmp_path / "b.json", {"tuning": changed})
    (tmp_path / "text.json").write_text("not json")
    (tmp_path / "other.json").write_text('{"a": 1}')
    none = _bench_json(tmp_path / "none.json", {})
    cases = {
        (a, b): f"tagcast: error: {b}: case 'shared CT organs', method 'watershed' differs from "
                "an earlier file's run; give only one of them",
        (tmp_path / "text.json",): f"tagcast: error: {tmp_path / 'text.json'} is not JSON: give "
                                   "a file that `python3 -m benchmarks.interactive_bench --json "
                                   "FILE` wrote",
        (tmp_path / "other.json",): f"tagcast: error: {tmp_path / 'other.json'} is JSON but not "
                                    "an interactive_bench --json file (no 'means' key)",
        (tmp_path / "missing.json",): f"tagcast: error: cannot read {tmp_path / 'missing.json'}: "
                                      "No such file or directory",
        (none,): f"tagcast: error: no case results in {none}: each was run with --cases none "
                 "(run interactive_bench on some cases)",
        (a, "--default", "geodesic"): f"tagcast: error: the default method 'geodesic' was run on "
                                      f"no case of {a} (--default names another)",
    }
    for args, line in cases.items():
        out = _run(*args)
        assert (out.returncode, out.stdout, out.stderr.splitlines()) == (2, "", [line])


def test_an_unwritable_json_output_is_refused_before_reading(tmp_path):
    a = _bench_json(tmp_path / "a.json", {"tuning": TUNING})
    out = _run(a, "--json", tmp_path / "no_such_folder" / "t.json")
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.startswith("tagcast: error: ") and len(out.stderr.splitlines()) == 1
    assert not (tmp_path / "no_such_folder").exists()


def test_the_peers_are_the_benchmarks_own():
    from benchmarks import interactive_bench
    assert tt.PEERS == interactive_bench.PEERS


def test_an_older_run_adds_tagcast_methods_to_the_oracle_but_not_its_peers(tmp_path):
    a = _bench_json(tmp_path / "a.json", {"tuning": TUNING, "held_out_6": HELD_OUT_6})
    older = json.loads(json.dumps({"tuning": TUNING}))
    older["tuning"]["shared CT organs"]["FastGrowCut"]["dice"] = _ramp(0.50, 0.70)  # unpadded
    older["tuning"]["shared CT organs"]["blobs"] = _res(_ramp(0.50, 0.90))
    older["tuning"]["a case not in the 30"] = {"adaptive": _res(_ramp(0.1, 0.2))}
    b = _bench_json(tmp_path / "older.json", older)
    out = _run(a, "--oracle-from", b)
    assert out.returncode == 0, out.stderr
    assert "| 0.900 (`blobs` of 3) |" in _row(out.stdout, "tuning")   # the CT row
    assert "a case not in the 30" not in out.stdout
    # as a plain input the older run's other FastGrowCut is refused
    assert _run(a, b).returncode == 2


def test_reads_what_interactive_bench_writes(tmp_path):
    """The benchmark's own JSON (a --quick run: 6 synthetic cases, 2 rounds) → one row per
    case; the names say the run's R."""
    bench = subprocess.run(
        [sys.executable, "-m", "benchmarks.interactive_bench", "--quick", "--methods",
         "adaptive,watershed", "--timing", "0", "--json", str(tmp_path / "q.json")],
        cwd=REPO, capture_output=True, text=True, timeout=HANG_S)
    assert bench.returncode == 0, bench.stderr[-2000:]
    out = _run(tmp_path / "q.json")
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("Targets of issue 18 over 6 cases (tuning, held-out), "
                                 "`adaptive` after 2 rounds")
    assert "| **6 of 6** | 4/4 | 2/2 | — |" in _row(
        out.stdout, "issue: a seed voxel never changes label")
    assert _row(out.stdout, "issue: after 2 rounds ≥ best peer + 0.03")
    assert sum(ln.startswith("| tuning | synthetic: ") for ln in out.stdout.splitlines()) == 4


def test_an_oracle_run_does_not_replace_the_main_runs_times(tmp_path):
    """The first-grow target compares the default with the FastGrowCut of the same run: an
    oracle-only file's rows of a method the main run holds (same Dice) keep the main run's
    CPU times (session 9's table took 19 cases' default times from the ceiling run)."""
    a = _bench_json(tmp_path / "a.json", {"tuning": TUNING, "held_out_6": HELD_OUT_6})
    older = json.loads(json.dumps({"tuning": TUNING}))
    older["tuning"]["shared CT organs"]["adaptive"]["first_cpu_s"] = 9.0   # > FastGrowCut's 5.0
    b = _bench_json(tmp_path / "older.json", older)
    name = "issue: first grow no slower than FastGrowCut (one cold grow per case)"
    alone, merged = _run(a), _run(a, "--oracle-from", b)
    assert alone.returncode == 0 and merged.returncode == 0, merged.stderr
    # slower than FastGrowCut: the lesion (0.05 vs 0.04 s) and atlas A (2.0 vs 1.5 s); the CT's
    # 0.9 vs 5.0 s stays met (the older file's 9.0 s made it 1 of 4)
    assert "| **2 of 4** |" in _row(alone.stdout, name)
    assert _row(merged.stdout, name) == _row(alone.stdout, name)
