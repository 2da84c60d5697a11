"""Libraries' deprecation notices stay off a command's stderr (numcodecs turns its crc32c notice
on with a ``once`` filter of its own: a user of ``tagcast view X.ome.zarr`` saw two lines of it);
real warnings still show, and ``--debug`` shows the notices too."""

from __future__ import annotations

import subprocess
import sys
import textwrap

from tests.waiting import HANG_S

SCRIPT = textwrap.dedent("""
    import sys, warnings
    from tagcast.cli.run_guard import guarded

    def command(args):
        warnings.filterwarnings("once", category=DeprecationWarning)   # as numcodecs does
        warnings.warn("old api, use the new one", DeprecationWarning)
        warnings.warn("will change in 3.0", FutureWarning)
        warnings.warn("the labels look odd", UserWarning)
        return 0

    sys.exit(guarded(command, None, debug=sys.argv[1] == "debug"))
""")


def _stderr(mode):
    res = subprocess.run([sys.executable, "-c", SCRIPT, mode], capture_output=True, text=True,
                         timeout=HANG_S)
    assert res.returncode == 0, res.stderr
    return res.stderr


def test_a_library_deprecation_notice_is_not_shown_but_a_warning_is():
    err = _stderr("plain")
    assert "old api" not in err and "will change" not in err
    assert "the labels look odd" in err


def test_debug_shows_the_notices():
    err = _stderr("debug")
    assert "old api" in err and "will change" in err
