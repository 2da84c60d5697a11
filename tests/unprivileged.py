"""Run a command as a process that file modes apply to, also when the tests run as root (CI).

Root ignores a folder's missing write bit (CAP_DAC_OVERRIDE) and a file's missing read bit
(CAP_DAC_READ_SEARCH): a test of "cannot write there" passed vacuously or had to skip.  As root,
:func:`unprivileged` prefixes ``setpriv`` dropping those two capabilities (inheritable and
bounding set, so the command and its children lack them), after checking once that it works:
a probe must fail to create a file in a mode-0555 folder.  Where it cannot (no setpriv, or a
container that refuses it) the test is skipped and says why."""

from __future__ import annotations

import functools
import os
import shutil
import subprocess
import tempfile

import pytest

_DROP = "-dac_override,-dac_read_search"


def _prefix() -> list[str]:
    return ["setpriv", f"--inh-caps={_DROP}", f"--bounding-set={_DROP}", "--"]


@functools.lru_cache(maxsize=1)
def _why_not() -> str | None:
    """None when a setpriv'd process is refused a read-only folder, else the reason it is not."""
    if shutil.which("setpriv") is None:
        return "running as root and setpriv (util-linux) is not installed: file modes do not apply"
    with tempfile.TemporaryDirectory() as d:
        ro = os.path.join(d, "ro")
        os.mkdir(ro, 0o555)
        try:
            probe = subprocess.run([*_prefix(), "sh", "-c", f"touch '{ro}/probe'"],
                                   capture_output=True, text=True, timeout=60)
        finally:
            os.chmod(ro, 0o755)
        if os.path.exists(os.path.join(ro, "probe")):
            return "running as root and setpriv did not drop CAP_DAC_OVERRIDE: file modes do not apply"
        if "Permission denied" not in probe.stderr:
            return f"running as root and setpriv failed: {probe.stderr.strip()[:200]}"
    return None


def unprivileged(argv: list[str]) -> list[str]:
    """``argv`` as a process the file modes apply to (skips the test where that is impossible)."""
    if os.geteuid() != 0:
        return list(argv)
    why = _why_not()
    if why is not None:
        pytest.skip(why)
    return [*_prefix(), *argv]
