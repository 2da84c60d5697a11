"""The CLI shell: one-line errors, exit status 2, no tracebacks."""

import subprocess
import sys

from tests.conftest import REPO
from tests.waiting import HANG_S


def _tagcast(*args, env=None):
    return subprocess.run([sys.executable, "-m", "tagcast", *args], cwd=REPO, capture_output=True,
                          text=True, timeout=HANG_S, env=env)


def test_help_lists_the_commands():
    out = _tagcast("--help")
    assert out.returncode == 0
    for name in ("view", "info", "render", "segment"):
        assert name in out.stdout


def test_unknown_option_is_a_one_line_usage_error():
    out = _tagcast("info", "--no-such-option")
    assert out.returncode == 2
    assert "tagcast: error:" in out.stderr and "Traceback" not in out.stderr
