"""The two benchmark scripts run (``--quick``) and print their tables: they must not rot."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from tests.waiting import HANG_S

pytestmark = pytest.mark.slow  # CI's lower-bound step runs the fast tests only

REPO = Path(__file__).resolve().parents[2]


def _run(script, tmp_path):
    out = subprocess.run([sys.executable, str(REPO / "benchmarks" / script), "--quick",
                          "--json", str(tmp_path / "out.json")],
                         capture_output=True, text=True, timeout=HANG_S, cwd=REPO)
    assert out.returncode == 0, out.stderr[-2000:]
    assert (tmp_path / "out.json").stat().st_size > 0
    return out.stdout


def test_segment_bench_quick(tmp_path):
    text = _run("segment_bench.py", tmp_path)
    assert "| 32×32×32 |" in text and "| 128×128 |" in text and "wall ratio" in text


def test_segment_quality_quick(tmp_path):
    text = _run("segment_quality.py", tmp_path)
    assert "| default |" in text and "| multi-Otsu + vote |" in text and "fg ARI" in text
    assert "Held-out cases" in text and "| KMeans+MV3 |" in text


def test_phantom_is_small_and_labelled():
    sys.path.insert(0, str(REPO))
    from benchmarks.phantoms import make_phantom

    img, truth = make_phantom(16, setting="hard", ndim=2, seed=3)
    assert img.shape == truth.shape == (16, 16) and img.dtype == np.float32
    assert set(np.unique(truth).tolist()) <= set(range(6)) and truth.max() >= 4


def test_ari_and_dice_metrics():
    sys.path.insert(0, str(REPO))
    from benchmarks.segment_quality import adjusted_rand_index, matched_dice

    a = np.array([0, 0, 1, 1, 2, 2])
    assert adjusted_rand_index(a, a[::-1] * 0 + np.array([5, 5, 3, 3, 4, 4])) == 1.0
    assert adjusted_rand_index(a, np.array([0, 1, 0, 1, 0, 1])) < 0.1
    np.testing.assert_allclose(matched_dice(a, np.array([2, 2, 0, 0, 1, 1]), 3), [1, 1, 1])


@pytest.mark.parametrize("modality", ["mr", "ct"])
def test_split_rule_variant_reproduces_the_pipelines_split(modality):
    """The table's split-rule variants rerun phase 1.6's end outside the pipeline: with the
    default rule they must give the pipeline's own labels, or their rows compare nothing."""
    sys.path.insert(0, str(REPO))
    from benchmarks.segment_cases import blob_phantom
    from benchmarks.segment_quality import Case, SplitRule
    from tagcast.segmentation import segment

    img, truth = blob_phantom(32, seed=1)
    if modality == "ct":
        img = (img - img.min()) * 4.0 - 1000.0  # Hounsfield-like: air at −1000
    case = Case("blobs", img, truth + 1, (1, 1, 1), 5, "tissues", real=False)
    labels, n_objects, got = SplitRule(distance="voxels").run(case)
    res = segment(img, k=5, spacing=(1, 1, 1))
    assert got == res.report.modality == modality
    np.testing.assert_array_equal(labels, res.labels)
    assert n_objects == len(res.objects) and res.report.split_created >= 1
