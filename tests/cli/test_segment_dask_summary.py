"""The line ``tagcast segment`` prints at the end says the same with either engine (WALK,
session 3): ``--engine dask`` said "145 objects from k=5 clusters (16 added by the epsilon
split)" where the memory engine says "(16 added by the epsilon split, 124 by the neck split;
modality ct: …)" for the same labels — the 124 were unaccounted for."""

from __future__ import annotations

import re

import pytest

pytest.importorskip("distributed")
pytest.importorskip("zarr")

from tests.cli.test_segment_dask import _env, _tagcast, params_file, volume  # noqa: E402, F401

pytestmark = pytest.mark.slow


def _summary(stdout: str) -> str:
    """What the summary line says in its first brackets: the splits' counts and the modality."""
    line = next(ln for ln in stdout.splitlines() if " objects from k=" in ln)
    return re.search(r"clusters \((.*?)\) in ", line).group(1)


def test_the_dask_summary_line_accounts_for_the_objects_as_memory_does(volume, params_file,  # noqa: F811
                                                                        tmp_path):
    mem = _tagcast("segment", volume, "-o", tmp_path / "m.nii.gz", "--params", params_file, env=_env())
    dask = _tagcast("segment", volume, "-o", tmp_path / "d.nii.gz", "--engine", "dask", "--workers",
                    "1", "--chunks", "20", "--params", params_file, env=_env())
    assert mem.returncode == 0 and dask.returncode == 0, (mem.stderr, dask.stderr)
    said = _summary(dask.stdout)
    assert said == _summary(mem.stdout)
    assert re.fullmatch(r"\d+ added by the epsilon split, \d+ by the neck split; modality \w+: .+", said)
