"""``tagcast segment IN -o OUT --threads-per-worker 2`` (forgetting ``--engine dask``) ran the
memory engine and ignored the option, exit 0 (WALK, session 3): a dask-engine option without
``--engine dask`` is now one line, exit 2, before any work and with nothing written."""

from __future__ import annotations

import numpy as np
import pytest
from tagcast.cli.main import main


@pytest.fixture
def scan(tmp_path):
    import nibabel as nib

    data = (np.random.default_rng(0).normal(size=(16, 16, 8)) * 100).astype(np.int16)
    path = tmp_path / "scan.nii.gz"
    nib.save(nib.Nifti1Image(data, np.eye(4)), str(path))
    return path


@pytest.mark.parametrize("extra,named", [
    (["--threads-per-worker", "2"], "--threads-per-worker is an option of --engine dask"),
    (["--workers", "3"], "--workers is an option of --engine dask"),
    (["--memory-limit", "1GB", "--chunks", "32"], "--memory-limit, --chunks are options of --engine dask"),
    (["--scheduler", "tcp://127.0.0.1:8786"], "--scheduler is an option"),
])
def test_a_dask_option_without_the_dask_engine_is_refused(scan, tmp_path, capsys, extra, named):
    out = tmp_path / "seg.nii.gz"
    assert main(["segment", str(scan), "-o", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tagcast: error: ") and named in err[0], err
    assert "add --engine dask" in err[0]
    assert not out.exists()


def test_the_memory_engine_with_its_defaults_still_runs(scan, tmp_path, capsys):
    out = tmp_path / "seg.nii.gz"
    assert main(["segment", str(scan), "-o", str(out), "--k", "2", "--engine", "memory",
                 "--workers", "2", "--chunks", "128"]) == 0       # the defaults, spelled out
    assert out.exists()
