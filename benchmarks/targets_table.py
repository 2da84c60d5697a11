"""Issue 18's targets per case and per group, computed from ``interactive_bench --json`` files.

Reads one or more JSON files that ``python3 -m benchmarks.interactive_bench --json FILE`` wrote
(say, one run over the 30 seen cases and the judging run of a fresh group), merges their cases
(a case and method measured twice must agree, else it is refused) and prints, as markdown:

1. every target of issue 18 and the ones proposed since (docs/grow.md "Targets (issue 18)"),
   each with what was measured and on how many cases it is met, in all and per group;
2. per case, the default against the best peer at round 0 and after R rounds, and the *oracle*
   over tagcast's methods in the files (the best of them per case, picked with the truth);
3. per group, the default's mean against each peer's mean over the same cases.

The peers are the issue's: the marker watershed, ITK FastGrowCut and the random walker (skipped
on big volumes, so it counts on fewer cases; a group mean is compared on the cases it ran).
"Best peer" per case is the best of the three *on that case* — itself chosen with the truth;
"best single peer" of a group is the one peer the default's mean is furthest below (or least
above), each peer compared on the cases it ran.

    python3 -m benchmarks.targets_table all30.json
    python3 -m benchmarks.targets_table all30.json judge7.json --json targets.json
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

PEERS = ("watershed", "FastGrowCut", "random walker")   # as interactive_bench.PEERS
DEFAULT = "adaptive"
ROUNDS = 5
EPS = 1e-9   # the JSON's Dice are rounded to 4 decimals: a tie is a tie
CT_CASE = "shared CT organs"
GROUP_KEY = re.compile(r"^(tuning|held_out)(_\d+)?$")


class InputError(Exception):
    """A file that is not an interactive_bench JSON, or two that disagree."""


@dataclass
class Runs:
    """Every case of the files read: case → group and method → result; the 256³ timing row."""
    groups: dict[str, str] = field(default_factory=dict)         # case → group label
    results: dict[str, dict] = field(default_factory=dict)       # case → method → result
    timing: dict = field(default_factory=dict)
    timing_from: str | None = None
    rounds: int = ROUNDS
    files: list[str] = field(default_factory=list)


def group_label(key: str) -> str:
    """The JSON's group key as the benchmark's ``--cases`` spells it: held_out_6 → held-out-6."""
    return key.replace("_", "-")


def read_runs(paths, oracle_paths=()) -> Runs:
    """Merge the files' cases; a case+method in two files must have the same Dice per round.

    ``oracle_paths``: runs that only add tagcast's methods to the oracle of the cases ``paths``
    hold (their peers' rows are left out: an older run may have had another peer, such as the
    unpadded FastGrowCut of the sessions before e917e1b)."""
    runs = Runs()
    for path in map(Path, paths):
        _read_one(runs, path)
    if not runs.results:
        raise InputError(f"no case results in {', '.join(runs.files)}: each was run with "
                         "--cases none (run interactive_bench on some cases)")
    for path in map(Path, oracle_paths):
        _read_one(runs, path, oracle_only=True)
    return runs


def _read_one(runs: Runs, path: Path, oracle_only: bool = False) -> None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise InputError(f"cannot read {path}: {err.strerror or err}") from None
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise InputError(f"{path} is not JSON: give a file that "
                         "`python3 -m benchmarks.interactive_bench --json FILE` wrote") from None
    if not isinstance(data, dict) or "means" not in data:
        raise InputError(f"{path} is JSON but not an interactive_bench --json file "
                         "(no 'means' key)")
    if int(data.get("rounds", ROUNDS)) != runs.rounds and runs.files:
        raise InputError(f"{path} was run with --rounds {data.get('rounds')}, "
                         f"{runs.files[0]} with {runs.rounds}: give runs of one R")
    runs.rounds = int(data.get("rounds", ROUNDS))
    runs.files.append(str(path) + (" (oracle only)" if oracle_only else ""))
    for key, cases in data.items():
        if GROUP_KEY.match(key) and isinstance(cases, dict):
            if oracle_only:
                cases = {c: {m: r for m, r in by.items() if not _is_peer(m)}
                         for c, by in cases.items() if c in runs.results}
            _merge_group(runs, path, group_label(key), cases, keep=oracle_only)
    if data.get("timing") and not oracle_only:
        runs.timing, runs.timing_from = data["timing"], str(path)


def _is_peer(method: str) -> bool:
    return method in PEERS or method.startswith("FastGrowCut")


def _merge_group(runs: Runs, path: Path, group: str, cases: dict, keep: bool = False) -> None:
    """Add the file's cases; ``keep`` (an oracle-only file): a method the runs already hold
    keeps its row — its Dice must agree, but its CPU times stay the main run's, so a case's
    first grow is compared with the FastGrowCut of the same run (session 9's table took the
    default's times of 19 cases from the 11-method ceiling run: 3D nuclei 0.082 s and brain2
    0.075 s there, 0.045 s and 0.041 s in all30, beside all30's FastGrowCut)."""
    for case, by in cases.items():
        if runs.groups.get(case, group) != group:
            raise InputError(f"{path}: case {case!r} is in group {group} here and "
                             f"{runs.groups[case]} in an earlier file")
        runs.groups[case] = group
        have = runs.results.setdefault(case, {})
        for method, res in by.items():
            if not isinstance(res, dict) or not isinstance(res.get("dice"), list):
                raise InputError(f"{path}: case {case!r}, method {method!r} has no Dice list")
            if method in have and have[method]["dice"] != res["dice"]:
                raise InputError(f"{path}: case {case!r}, method {method!r} differs from an "
                                 "earlier file's run; give only one of them")
            if not (keep and method in have):
                have[method] = res


def dice_at(res: dict, r: int) -> float:
    """Mean Dice after round r (the last round run when the list is shorter: rounds past R run
    only while a method is under 0.90, so a shorter list ended at ≥ 0.90)."""
    d = res["dice"]
    return float(d[min(r, len(d) - 1)])


def drops_in(res: dict, r: int) -> int:
    """Rounds among 1…r that lowered the mean Dice."""
    d = res["dice"][:r + 1]
    return sum(1 for a, b in zip(d, d[1:]) if b < a - EPS)


@dataclass
class CaseRow:
    """One case's figures: the default, the best peer at 0 and R, the oracle, the costs."""
    case: str
    group: str
    ours0: float
    oursR: float
    ours10: float
    peer0: float | None
    peer0_name: str | None
    peerR: float | None
    peerR_name: str | None
    oracleR: float
    oracle_name: str
    oracle_of: int
    seed_changes: int
    drops: int
    drops_R: int
    ws_drops_R: int | None
    first_cpu: float | None
    fgc_first_cpu: float | None
    voxels: int | None


def case_row(case: str, group: str, by: dict, rounds: int, default: str) -> CaseRow | None:
    """The figures of one case, or None when the default was not run on it."""
    if default not in by:
        return None
    ours = by[default]
    peers = {m: r for m, r in by.items() if m in PEERS}
    b0 = max(peers, key=lambda m: dice_at(peers[m], 0)) if peers else None
    bR = max(peers, key=lambda m: dice_at(peers[m], rounds)) if peers else None
    tagcast = {m: r for m, r in by.items() if not _is_peer(m)}
    orc = max(tagcast, key=lambda m: dice_at(tagcast[m], rounds))
    ws = peers.get("watershed")
    fgc = peers.get("FastGrowCut")
    return CaseRow(
        case=case, group=group, ours0=dice_at(ours, 0), oursR=dice_at(ours, rounds),
        ours10=dice_at(ours, 10),
        peer0=dice_at(peers[b0], 0) if b0 else None, peer0_name=b0,
        peerR=dice_at(peers[bR], rounds) if bR else None, peerR_name=bR,
        oracleR=dice_at(tagcast[orc], rounds), oracle_name=orc, oracle_of=len(tagcast),
        seed_changes=int(ours.get("seed_changes", 0)), drops=int(ours.get("drops", 0)),
        drops_R=drops_in(ours, rounds), ws_drops_R=drops_in(ws, rounds) if ws else None,
        first_cpu=ours.get("first_cpu_s"), fgc_first_cpu=fgc.get("first_cpu_s") if fgc else None,
        voxels=ours.get("voxels"))


def case_rows(runs: Runs, default: str = DEFAULT) -> list[CaseRow]:
    rows = [case_row(c, runs.groups[c], by, runs.rounds, default)
            for c, by in runs.results.items()]
    rows = [r for r in rows if r is not None]
    if not rows:
        raise InputError(f"the default method {default!r} was run on no case of "
                         f"{', '.join(runs.files)} (--default names another)")
    return rows


# ---------------------------------------------------------------------------------------------
# the per-case targets: name → test(row) → True / False / None (does not apply to the case)


def _has_peer(test):
    return lambda r: None if r.peerR is None else test(r)


CASE_TARGETS = {
    "issue: after 5 rounds ≥ best peer + 0.03":
        _has_peer(lambda r: r.oursR - r.peerR >= 0.03 - EPS),
    "issue: round 0 ≥ best peer":
        _has_peer(lambda r: r.ours0 >= r.peer0 - EPS),
    "issue: ≥ 0.88 on the shared CT organs after 5 rounds":
        lambda r: (r.oursR >= 0.88 - EPS) if r.case == CT_CASE else None,
    "issue: first grow no slower than FastGrowCut (one cold grow per case)":
        lambda r: None if r.fgc_first_cpu is None or r.first_cpu is None
        else r.first_cpu <= r.fgc_first_cpu,
    "issue: a seed voxel never changes label":
        lambda r: r.seed_changes == 0,
    "issue: no round lowers the mean Dice (every round run)":
        lambda r: r.drops == 0,
    "proposed: after 5 rounds ≥ best peer − 0.02":
        _has_peer(lambda r: r.oursR >= r.peerR - 0.02 - EPS),
    "proposed: round 0 ≥ best peer (− 0.02 where it is ≥ 0.92)":
        _has_peer(lambda r: r.ours0 >= r.peer0 - (0.02 if r.peer0 >= 0.92 else 0.0) - EPS),
    "proposed: after 5 rounds ≥ best peer + 0.03, or ≥ 0.95":
        _has_peer(lambda r: r.oursR >= min(r.peerR + 0.03, 0.95) - EPS),
    "proposed: ≥ 0.85 on the shared CT organs after 10 rounds":
        lambda r: (r.ours10 >= 0.85 - EPS) if r.case == CT_CASE else None,
    "proposed: drops in rounds 1…5 ≤ the watershed's":
        lambda r: None if r.ws_drops_R is None else r.drops_R <= r.ws_drops_R,
    "proposed: no slower than FastGrowCut at ≥ 0.2 M voxels, ≤ it + 0.02 s below":
        lambda r: None if r.fgc_first_cpu is None or r.first_cpu is None or r.voxels is None
        else r.first_cpu <= r.fgc_first_cpu + (0.0 if r.voxels >= 200_000 else 0.02),
    "revised: after 5 rounds ≥ best peer − 0.05":
        _has_peer(lambda r: r.oursR >= r.peerR - 0.05 - EPS),
    "revised: round 0 ≥ best peer − 0.05":
        _has_peer(lambda r: r.ours0 >= r.peer0 - 0.05 - EPS),
    # not targets: what the best of tagcast's methods per case (picked with the truth) reaches
    "ceiling: the oracle over tagcast's methods, after 5 rounds ≥ best peer + 0.03":
        _has_peer(lambda r: r.oracleR - r.peerR >= 0.03 - EPS),
    "ceiling: the oracle over tagcast's methods, after 5 rounds ≥ best peer − 0.02":
        _has_peer(lambda r: r.oracleR >= r.peerR - 0.02 - EPS),
    "ceiling: the oracle over tagcast's methods, after 5 rounds ≥ best peer − 0.05":
        _has_peer(lambda r: r.oracleR >= r.peerR - 0.05 - EPS),
}


def count_met(rows: list[CaseRow], test) -> tuple[int, int]:
    """(cases met, cases the target applies to)."""
    verdicts = [test(r) for r in rows]
    applies = [v for v in verdicts if v is not None]
    return sum(bool(v) for v in applies), len(applies)


def groups_of(rows: list[CaseRow]) -> list[str]:
    """The groups in the order their cases came."""
    return list(dict.fromkeys(r.group for r in rows))


# ---------------------------------------------------------------------------------------------
# group means: the default against each peer on the cases both ran


def group_means(runs: Runs, rows: list[CaseRow], default: str = DEFAULT) -> dict:
    """group (and "all") → {default r0/rR mean, cases, per peer: its mean and the default's over
    the cases it ran, the best single peer, the per-case best peer's mean}."""
    out = {}
    for group in groups_of(rows) + ["all"]:
        mine = [r for r in rows if group == "all" or r.group == group]
        names = [r.case for r in mine]
        g = {"cases": len(mine),
             "ours_r0": _mean(r.ours0 for r in mine), "ours_rR": _mean(r.oursR for r in mine),
             "oracle_rR": _mean(r.oracleR for r in mine),
             "per_case_best_peer_rR": _mean(r.peerR for r in mine if r.peerR is not None),
             "drops": sum(r.drops for r in mine), "drops_R": sum(r.drops_R for r in mine),
             "peers": {}}
        for peer in PEERS:
            ran = [c for c in names if peer in runs.results[c]]
            if not ran:
                continue
            res = runs.results
            g["peers"][peer] = {
                "cases": len(ran),
                "peer_r0": _mean(dice_at(res[c][peer], 0) for c in ran),
                "peer_rR": _mean(dice_at(res[c][peer], runs.rounds) for c in ran),
                "ours_r0": _mean(dice_at(res[c][default], 0) for c in ran),
                "ours_rR": _mean(dice_at(res[c][default], runs.rounds) for c in ran),
                "drops_R": sum(drops_in(res[c][peer], runs.rounds) for c in ran)}
        if g["peers"]:   # the peer the default fares worst against, each on its own cases
            best = min(g["peers"],
                       key=lambda p: g["peers"][p]["ours_rR"] - g["peers"][p]["peer_rR"])
            p = g["peers"][best]
            g["best_single_peer"] = best
            g["margin_rR"] = round(p["ours_rR"] - p["peer_rR"], 4)
        out[group] = g
    return out


def _mean(values) -> float | None:
    v = list(values)
    return round(sum(v) / len(v), 4) if v else None


GROUP_TARGETS = {
    "proposed: group mean after 5 rounds ≥ best single peer + 0.03":
        lambda g: None if "margin_rR" not in g else g["margin_rR"] >= 0.03 - EPS,
    "revised: group mean after 5 rounds ≥ every peer's, on the cases each ran":
        lambda g: None if not g["peers"] else all(
            p["ours_rR"] >= p["peer_rR"] - EPS for p in g["peers"].values()),
}


# ---------------------------------------------------------------------------------------------
# the timing row (256³ in one process): first grow ÷ watershed, re-grow ÷ first grow


def timing_targets(timing: dict, default: str = DEFAULT) -> dict:
    """target → (measured text, met) from the ``--timing`` row; empty when it was not run."""
    ours = timing.get(default)
    if not ours:
        return {}
    first = ours["first_cpu_s"]
    out = {}
    ws = timing.get("watershed", {}).get("first_cpu_s")
    fgc = timing.get("FastGrowCut", {}).get("first_cpu_s")
    if ws:
        out["issue: first grow at the timing edge ≤ 2× the watershed's CPU"] = (
            f"{first:.2f} vs {ws:.2f} s: {first / ws:.2f}×", first <= 2 * ws)
    if fgc:
        out["issue: first grow at the timing edge no slower than FastGrowCut"] = (
            f"{first:.2f} vs {fgc:.2f} s: {first / fgc:.2f}×", first <= fgc)
    shown = ours.get("regrow_cpu_s")
    if shown is not None and first:
        out["issue: re-grow after one stroke ≤ 0.3× a first grow (the one shown)"] = (
            f"{shown:.3f} s: {shown / first:.3f}×", shown <= 0.3 * first)
    exact = ours.get("exact_regrow_cpu_s")
    if exact is not None and first:
        out["issue: the exact re-grow that replaces it ≤ 0.3× a first grow"] = (
            f"{exact:.3f} s: {exact / first:.3f}×", exact <= 0.3 * first)
        out["proposed: the exact re-grow ≤ 1× a first grow (cancelled by the next stroke)"] = (
            f"{exact / first:.3f}×", exact <= first)
    return out


# ---------------------------------------------------------------------------------------------
# the report


def report(runs: Runs, default: str = DEFAULT) -> dict:
    """Everything the tables print, as plain data (the ``--json`` output)."""
    rows = case_rows(runs, default)
    groups = groups_of(rows)
    means = group_means(runs, rows, default)
    targets = {}
    for name, test in CASE_TARGETS.items():
        met, n = count_met(rows, test)
        if n == 0:
            continue
        per_group = {g: count_met([r for r in rows if r.group == g], test) for g in groups}
        targets[_with_rounds(name, runs.rounds)] = {"met": met, "of": n,
                         "per_group": {g: list(v) for g, v in per_group.items() if v[1]},
                         "missed": [r.case for r in rows if test(r) is False]}
    group_targets = {}
    for name, test in GROUP_TARGETS.items():
        verdicts = {g: test(means[g]) for g in groups + ["all"]}
        verdicts = {g: v for g, v in verdicts.items() if v is not None}
        if verdicts:
            group_targets[_with_rounds(name, runs.rounds)] = verdicts
    return {"default": default, "rounds": runs.rounds, "files": runs.files,
            "timing_from": runs.timing_from,
            "cases": [r.__dict__ for r in rows], "targets": targets,
            "group_targets": group_targets, "group_means": means,
            "timing_targets": {k: {"measured": t, "met": m}
                               for k, (t, m) in timing_targets(runs.timing, default).items()}}


def _with_rounds(name: str, rounds: int) -> str:
    """A target's name for a run of R rounds (the issue's names say 5)."""
    return name.replace("after 5 rounds", f"after {rounds} rounds").replace(
        "rounds 1…5", f"rounds 1…{rounds}")


def _f(v, fmt="{:.3f}"):
    return "—" if v is None else fmt.format(v)


def markdown(rep: dict) -> str:
    """The report's three tables as markdown."""
    rounds, default = rep["rounds"], rep["default"]
    n = len(rep["cases"])
    groups = list(dict.fromkeys(c["group"] for c in rep["cases"]))
    out = [f"Targets of issue 18 over {n} cases ({', '.join(groups)}), `{default}` after "
           f"{rounds} rounds; from {', '.join(rep['files'])}.", "",
           "| target | met | " + " | ".join(groups) + " | missed on |",
           "|---|---|" + "---|" * len(groups) + "---|"]
    for name, t in rep["targets"].items():
        cells = [("{}/{}".format(*t["per_group"][g]) if g in t["per_group"] else "—")
                 for g in groups]
        missed = ", ".join(t["missed"]) if len(t["missed"]) <= 8 else \
            f"{len(t['missed'])} cases"
        out.append(f"| {name} | **{t['met']} of {t['of']}** | " + " | ".join(cells)
                   + f" | {missed or '—'} |")
    for name, verdicts in rep["group_targets"].items():
        met = sum(v for g, v in verdicts.items() if g != "all")
        of = sum(1 for g in verdicts if g != "all")
        cells = [("yes" if verdicts[g] else "no") if g in verdicts else "—" for g in groups]
        allv = verdicts.get("all")
        out.append(f"| {name} | **{met} of {of} groups**; all {n} cases together: "
                   f"{'yes' if allv else 'no'} | " + " | ".join(cells) + " | — |")
    for name, t in rep["timing_targets"].items():
        out.append(f"| {name} | {'**yes**' if t['met'] else '**no**'}: {t['measured']} "
                   f"({rep['timing_from']}) | " + " | ".join("—" for _ in groups) + " | — |")
    out += ["", f"| group | case | {default} 0 → {rounds} | best peer 0 | best peer {rounds} | "
            f"margin 0 | margin {rounds} | oracle over tagcast's methods ({rounds}) | drops |",
            "|---|---|---|---|---|---|---|---|---|"]
    for c in rep["cases"]:
        m0 = None if c["peer0"] is None else c["ours0"] - c["peer0"]
        mR = None if c["peerR"] is None else c["oursR"] - c["peerR"]
        out.append(
            f"| {c['group']} | {c['case']} | {c['ours0']:.3f} → {c['oursR']:.3f} | "
            f"{_f(c['peer0'])} ({c['peer0_name']}) | {_f(c['peerR'])} ({c['peerR_name']}) | "
            f"{_f(m0, '{:+.3f}')} | {_f(mR, '{:+.3f}')} | {c['oracleR']:.3f} "
            f"(`{c['oracle_name']}` of {c['oracle_of']}) | {c['drops']} |")
    out += ["", f"| group | cases | {default} 0 → {rounds} | per-case best peer {rounds} | "
            f"oracle {rounds} | " + " | ".join(f"{p} {rounds} ({default} on its cases)"
                                               for p in PEERS)
            + f" | best single peer | margin {rounds} |",
            "|---|---|---|---|---|" + "---|" * len(PEERS) + "---|---|"]
    for g, m in rep["group_means"].items():
        cells = []
        for p in PEERS:
            q = m["peers"].get(p)
            cells.append("—" if q is None else
                         f"{q['peer_rR']:.4f} ({q['ours_rR']:.4f}, {q['cases']} cases)")
        out.append(f"| {g} | {m['cases']} | {m['ours_r0']:.4f} → {m['ours_rR']:.4f} | "
                   f"{_f(m['per_case_best_peer_rR'], '{:.4f}')} | {m['oracle_rR']:.4f} | "
                   + " | ".join(cells) + f" | {m.get('best_single_peer', '—')} | "
                   f"{_f(m.get('margin_rR'), '{:+.4f}')} |")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("json_files", nargs="+", metavar="JSON",
                    help="files `interactive_bench --json` wrote (their cases are merged)")
    ap.add_argument("--oracle-from", action="append", default=[], metavar="JSON",
                    help="a run whose tagcast methods join the oracle of these cases only "
                         "(its peers are left out); may be given more than once")
    ap.add_argument("--default", default=DEFAULT, help=f"the method judged (default {DEFAULT})")
    ap.add_argument("--json", metavar="OUT", help="also write the figures as JSON")
    args = ap.parse_args(argv)
    from tagcast.atomic import atomic_write_text, check_writable
    from tagcast.errors import TagcastError
    try:
        if args.json:   # outputs are checked before the work starts
            check_writable(args.json, force=True, what="the --json file")
        rep = report(read_runs(args.json_files, args.oracle_from), args.default)
        if args.json:
            atomic_write_text(args.json, json.dumps(rep, indent=1) + "\n", force=True)
    except (InputError, TagcastError) as err:
        print(f"tagcast: error: {err}", file=sys.stderr)
        return 2
    sys.stdout.write(markdown(rep))
    return 0


if __name__ == "__main__":
    sys.exit(main())
