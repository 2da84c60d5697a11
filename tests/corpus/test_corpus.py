"""The bad-input corpus (issue 23) through the real CLI, in-process.

Every case of :mod:`tests.corpus.generate` must end with exactly one stderr line
``tagcast: error: …`` (naming the file to blame where there is one), exit status 2, no
traceback, none of its outputs and no temporary or claim file left anywhere in the corpus.  A
case that hangs is stopped after a few seconds by SIGALRM and counted as a hang.  The test
prints how many cases ran and their outcomes (``pytest -s`` shows it; failures list them).
"""

from __future__ import annotations

import contextlib
import io
import os
import signal
from collections import Counter
from pathlib import Path

import pytest

from tagcast.cli.main import main
from tests.corpus.generate import build

HANG_S = 20


class _Hang(BaseException):
    pass


def _on_alarm(signum, frame):  # noqa: ARG001
    raise _Hang()


def _leftovers(root: Path) -> set[str]:
    """Temporaries and claims anywhere in the corpus (zarr stores are not entered: writers put
    their temporaries beside an output, never inside a store)."""
    found = set()
    for folder, dirs, files in os.walk(root):
        for name in dirs + files:
            if name.startswith(".tagcast-") or ".partial-" in name:
                found.add(os.path.relpath(os.path.join(folder, name), root))
        dirs[:] = [d for d in dirs if not d.endswith(".zarr")]
    return found


def run_case(case, root: Path) -> str:
    """'clean' or what went wrong."""
    err, out = io.StringIO(), io.StringIO()
    before = _leftovers(root)
    old = signal.signal(signal.SIGALRM, _on_alarm)
    signal.alarm(HANG_S)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            try:
                rc = main(case.argv)
            except SystemExit as stop:    # argparse
                rc = stop.code
    except _Hang:
        return f"hang (> {HANG_S} s)"
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    lines = err.getvalue().strip().splitlines()
    if rc != 2:
        return f"exit {rc}: {' | '.join(lines)[:300]}"
    if len(lines) != 1 or not lines[0].startswith("tagcast: error: "):
        return f"{len(lines)} stderr lines: {' | '.join(lines)[:300]}"
    if "Traceback" in err.getvalue() or "internal error" in lines[0]:
        return f"internal error: {lines[0][:300]}"
    if case.blame and case.blame not in lines[0]:
        return f"does not name {case.blame}: {lines[0][:300]}"
    left = [str(o) for o in case.outputs if os.path.lexists(o)]
    if left:
        return f"output left: {left}"
    new = _leftovers(root) - before
    if new:
        return f"partial files left: {sorted(new)}"
    return "clean"


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    root = tmp_path_factory.mktemp("corpus")
    return root, build(root)


def test_every_bad_input_is_one_clean_error_line(corpus, capsys):
    root, cases = corpus
    outcomes = [(case, run_case(case, root)) for case in cases]
    by_family = Counter((c.family, o == "clean") for c, o in outcomes)
    bad = [(c, o) for c, o in outcomes if o != "clean"]
    report = [f"bad-input corpus: {len(cases)} cases, {len(cases) - len(bad)} clean, "
              f"{len(bad)} not"]
    for family in dict.fromkeys(c.family for c in cases):
        report.append(f"  {family:12s} {by_family[(family, True)]:3d} clean "
                      f"{by_family[(family, False)]:3d} not")
    for c, o in bad:
        report.append(f"  NOT CLEAN [{c.family}] {c.name}: {o}")
    with capsys.disabled():
        print("\n" + "\n".join(report))
    assert not bad, "\n".join(report)
    assert len(cases) >= 150
