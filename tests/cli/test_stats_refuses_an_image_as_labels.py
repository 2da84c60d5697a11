"""`tagcast stats CT.nii.gz` — the scan given where the labels go (the arguments swapped, or
--image forgotten) — printed 1,710 one-voxel "objects" (every HU value a label), exit 0.  It is
refused in one line that says to give the label file first and the scan with --image."""

import numpy as np
from tagcast.cli.main import main

from tests.cli.test_stats_cli import _nifti


def test_a_ct_scan_given_as_labels_is_refused_with_the_fix(tmp_path, capsys):
    rng = np.random.default_rng(0)
    ct = rng.integers(-1024, 1500, (16, 18, 20)).astype(np.int16)     # HU: thousands of values
    path = _nifti(tmp_path / "ct.nii.gz", ct)
    out = tmp_path / "stats.csv"
    assert main(["stats", str(path), "--csv", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tagcast: error:") and "--image" in err[0], err
    assert not out.exists()


def test_labels_with_many_objects_are_still_counted(tmp_path, capsys):
    """A label map with thousands of non-negative values (instances, nuclei) is no image."""
    lab = np.arange(16 * 18 * 20, dtype=np.int32).reshape(16, 18, 20) % 3000
    path = _nifti(tmp_path / "instances.nii.gz", lab)
    assert main(["stats", str(path), "--no-surface"]) == 0
    assert len(capsys.readouterr().out.splitlines()) == 1 + 2999


def test_grow_refuses_the_scan_given_as_seeds(tmp_path, capsys):
    """`tagcast grow CT --seeds CT` made every voxel a seed and wrote the scan back as 1,711
    'objects', exit 0."""
    rng = np.random.default_rng(1)
    ct = rng.integers(-1024, 1500, (16, 18, 20)).astype(np.int16)
    path = _nifti(tmp_path / "ct.nii.gz", ct)
    out = tmp_path / "grown.nii.gz"
    assert main(["grow", str(path), "--seeds", str(path), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    # the same file as IMAGE and --seeds is refused as such (52093b5) before it is read
    assert len(err) == 1 and "--seeds names IMAGE itself" in err[0], err
    assert not out.exists()
