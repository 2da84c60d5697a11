"""The renderer package shortens libgomp's idle spin (numba's OpenMP layer) unless the user
chose a wait policy or spin count: the setting a render's child process sees."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

_SHOW = "import os, tagcast.renderer; print(os.environ.get('GOMP_SPINCOUNT'))"


@pytest.mark.parametrize("given,want", [({}, "10000"), ({"GOMP_SPINCOUNT": "5"}, "5"),
                                        ({"OMP_WAIT_POLICY": "ACTIVE"}, "None")])
def test_spin_default_and_the_users_setting(given, want):
    env = {k: v for k, v in os.environ.items() if k not in ("GOMP_SPINCOUNT", "OMP_WAIT_POLICY")}
    env.update(given)
    out = subprocess.run([sys.executable, "-c", _SHOW], env=env, capture_output=True, text=True,
                         check=True).stdout.split()
    assert out[-1] == want
