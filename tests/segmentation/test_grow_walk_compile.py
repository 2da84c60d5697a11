"""The first grow's "compiling kernels" note (``compile_notice.GROW_KERNELS``) lists the default
walk's kernels, and a first ``adaptive-walk`` grow compiles them whatever the seeds — also with
fewer than three objects, where no walk runs — so the note never promises a wait that does not
come, and no later grow compiles unannounced (fresh numba cache, in a subprocess)."""

import json
import os
import subprocess
import sys
import textwrap

import pytest

CODE = """
import json
import numpy as np
from tagcast import _numba_cache
from tagcast.cli.compile_notice import GROW_KERNELS
from tagcast.segmentation import SeedGrower
rng = np.random.default_rng(0)
img = rng.normal(0, 1, (12, 12, 8)).astype(np.float32)
img[:, 6:] += 5
seeds = np.zeros(img.shape, np.uint8)
seeds[2, 2, 4], seeds[2, 10, 4], seeds[11, 0, 0] = 1, 2, 9     # two objects: no walk
before = _numba_cache.uncached(GROW_KERNELS)
SeedGrower(img).grow(seeds, background=9)
print(json.dumps([before, _numba_cache.uncached(GROW_KERNELS)]))
"""


@pytest.mark.slow
def test_a_two_object_first_grow_compiles_every_kernel_the_note_lists(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    run = subprocess.run([sys.executable, "-c", textwrap.dedent(CODE)], env=env, cwd="/",
                         capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stderr
    before, after = json.loads(run.stdout.strip().splitlines()[-1])
    assert {"grow_walk_kernels.walk_system", "grow_walk_kernels.pcg_steps",
            "grow_walk_kernels.vote"} <= set(before)
    assert len(before) == 6 and after == []


PER_METHOD = """
import json, sys
import numpy as np
from tagcast import _numba_cache
from tagcast.cli.compile_notice import every_grow_kernel
from tagcast.segmentation import SeedGrower
rng = np.random.default_rng(0)
img = rng.normal(0, 1, (12, 12, 8)).astype(np.float32)
img[:, 6:] += 5
seeds = np.zeros(img.shape, np.uint8)
seeds[2, 2, 4], seeds[2, 10, 4], seeds[10, 2, 4], seeds[11, 11, 0] = 1, 2, 4, 9   # 3 objects
every = every_grow_kernel()                           # all the grow notes' kernels
before = _numba_cache.uncached(every)
SeedGrower(img, method=sys.argv[1]).grow(seeds, background=9)
print(json.dumps([before, _numba_cache.uncached(every)]))
"""


@pytest.mark.slow
@pytest.mark.parametrize("method", ["adaptive", "growcut"])
def test_a_first_grow_compiles_exactly_the_kernels_its_methods_note_lists(tmp_path, method):
    """Session 12: the note is per method — a first ``adaptive`` grow (or ``growcut``) on a
    fresh cache compiles the kernels its list names and none of the walk's (nor the other
    front's), three objects seeded."""
    from tagcast.cli.compile_notice import grow_kernels

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    run = subprocess.run([sys.executable, "-c", textwrap.dedent(PER_METHOD), method], env=env,
                         cwd="/", capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stderr
    before, after = json.loads(run.stdout.strip().splitlines()[-1])
    assert len(before) == 7                              # a fresh cache: none of them cached
    compiled = set(before) - set(after)
    assert compiled == {f"{m.rsplit('.', 1)[-1]}.{n}" for m, n in grow_kernels(method)}
    assert len(compiled) == 3 and not any(k.startswith("grow_walk_kernels") for k in compiled)
