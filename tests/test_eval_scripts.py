"""Every evaluation script (evaluation/eval_*.py) runs on a tiny input and writes what it promises.

Each script runs in its own process, as a user runs it (``python3 -m evaluation.<name> --quick``),
with figures and JSON going to a temporary folder.  The tests check the PNG files (valid, small,
the promised size), that the printed Markdown tables hold numbers that agree with the JSON, and the
few facts each study exists to show (e.g. tagged modes draw no colour that belongs to no object).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from tests.waiting import HANG_S

pytestmark = pytest.mark.slow  # CI's lower-bound step runs the fast tests only

REPO = Path(__file__).resolve().parents[1]
HAS_CT = (REPO.parent / "shared" / "data" / "totalseg" / "example_ct_sm.nii.gz").exists()
MAX_BYTES = 300 * 1024


def _egl_or_skip():
    try:
        import moderngl

        moderngl.create_standalone_context(backend="egl").release()
    except Exception as err:  # noqa: BLE001
        pytest.skip(f"no headless EGL OpenGL context: {err}")


def _run(name: str, tmp_path: Path, *extra: str) -> tuple[str, dict, Path]:
    out = tmp_path / name
    js = tmp_path / f"{name}.json"
    env = dict(os.environ, PYTHONPATH=str(REPO), MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, "-m", f"evaluation.{name}", "--quick", "--out", str(out),
                           "--json", str(js), *extra], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=HANG_S)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr
    return proc.stdout, json.loads(js.read_text()), out


def _png(path: Path) -> np.ndarray:
    from PIL import Image

    assert path.exists(), f"{path.name} was not written"
    assert 0 < path.stat().st_size <= MAX_BYTES, f"{path.name}: {path.stat().st_size} bytes"
    with Image.open(path) as im:
        assert im.format == "PNG"
        return np.asarray(im.convert("RGB"))


def _tables(stdout: str) -> list[list[list[str]]]:
    """Markdown tables in the output: list of rows (header and separator dropped)."""
    tables, cur = [], []
    for line in stdout.splitlines() + [""]:
        if line.startswith("|"):
            cur.append([c.strip() for c in line.strip().strip("|").split("|")])
        elif cur:
            tables.append([r for r in cur[2:]])
            cur = []
    assert tables, "no table printed"
    return tables


def _numbers(cell: str) -> list[float]:
    return [float(v) for v in re.findall(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?", cell)]


def test_colour_bands(tmp_path):
    _egl_or_skip()
    stdout, res, out = _run("eval_colour_bands", tmp_path)
    _png(out / "colour_bands.png")
    _png(out / "colour_bands_images.png")
    assert len(res["datasets"]) == (2 if HAS_CT else 1)
    printed = {}
    for table in _tables(stdout):
        for row in table:
            printed.setdefault(row[0], []).append(float(row[3]))
    for name, modes in res["datasets"].items():
        # tagged modes interpolate IDs, so every pixel is some object's colour or the background
        for mode in ("nearest", "snap", "membership"):
            assert modes[mode]["no_object_pixels"] == 0, (name, mode)
            assert modes[mode]["object_pixels"] > 100
        # interpolated RGBA blends neighbours: colour bands
        assert modes["rgba"]["pct_object_pixels_no_object_colour"] > 5.0, name
    printed_rgba = printed["rgba"]
    json_rgba = [round(m["rgba"]["pct_object_pixels_no_object_colour"], 3) for m in res["datasets"].values()]
    assert printed_rgba == pytest.approx(json_rgba, abs=1e-3)


def test_raycast_vs_tagged(tmp_path):
    _egl_or_skip()
    stdout, res, out = _run("eval_raycast_vs_tagged", tmp_path)
    names = ["demo"] + (["ct"] if HAS_CT else [])
    for n in names:
        img = _png(out / f"raycast_vs_tagged_{n}.png")
        assert img.shape[1] > img.shape[0] > 200          # a 5-column grid of panels
        rows = res["datasets"][n]["rows"]
        assert len(rows) == 4                             # all/focus × full/magnified
        for row in rows.values():
            assert all(ms > 0 for ms in row["cpu_ms"].values())
    tables = _tables(stdout)
    for table in tables[:-1]:
        for row in table:
            assert len(row) == 9
            assert all(len(_numbers(c)) == 1 for c in row[1:])
    _png(out / "beyond_the_paper.png")
    beyond = res["beyond"]["panels"]
    assert len(beyond) == 5 and len(tables[-1]) == 5
    skip_on = next(v for k, v in beyond.items() if k.endswith("brick skipping"))
    skip_off = next(v for k, v in beyond.items() if k.endswith("no skipping"))
    assert skip_on["samples_per_pixel"] <= skip_off["samples_per_pixel"]


def test_interpolation(tmp_path):
    stdout, res, out = _run("eval_interpolation", tmp_path)
    _png(out / "interpolation_error.png")
    last = {r["cell_class"]: r["error"] for r in res["rows"] if r["n"] == max(x["n"] for x in res["rows"])}
    # the paper's limitation: in cells with 3+ IDs snap picks only min or max; membership does better
    assert last[">=3"]["membership"] < last[">=3"]["snap"]
    assert last["2"]["membership"] == pytest.approx(last["2"]["snap"])
    assert last["2"]["rgba"] > last["2"]["snap"]
    assert "figure:" in stdout


def test_segmentation_figures(tmp_path):
    stdout, res, out = _run("eval_segmentation_figures", tmp_path)
    for f in ("segmentation_phantom_table", "segmentation_2d_examples", "segmentation_preprocessing",
              "segmentation_som_map"):
        _png(out / f"{f}.png")
    ex = res["examples_2d"]["images"]
    assert {"camera", "coffee"} <= set(ex) and (not HAS_CT or any(k.startswith("real CT") for k in ex))
    for d in ex.values():
        assert d["objects"] >= 2 and all(-1.0 <= v <= 1.0 for v in d["ari_vs"].values())
    pre = res["preprocessing"]["variants"]
    assert set(pre) == {"none", "median 3 (the default)", "global equalisation + median", "CLAHE + median"}
    printed = {row[0]: float(row[2]) for row in _tables(stdout)[2]}
    assert printed == {k: pytest.approx(v["ari_vs_clean"], abs=1e-3) for k, v in pre.items()}
    maps = res["som_map"]["maps"]
    assert maps["coffee"]["nodes_with_hits"] > 1


def test_performance_plots(tmp_path):
    _egl_or_skip()
    stdout, res, out = _run("eval_performance_plots", tmp_path)
    _png(out / "performance_render.png")
    _png(out / "performance_segmentation.png")
    rows = res["render"]["rows"]
    by = {(r["objects"], r["mode"], r["skip"]): r for r in rows}
    for (count, mode, skip), r in by.items():
        assert r["cpu_ms"] > 0
        if skip:  # skipping never adds samples; with few objects it removes some
            assert r["samples_per_pixel"] <= by[(count, mode, False)]["samples_per_pixel"] + 1e-9
    few = min(r["objects"] for r in rows)
    assert by[(few, "snap", True)]["samples_per_pixel"] < by[(few, "snap", False)]["samples_per_pixel"]
    seg = res["segmentation"]["rows"]
    assert [r["size"] for r in seg] == [16, 24] and all(r["seconds"] > 0 for r in seg)
    for table in _tables(stdout):
        for row in table:
            assert all(_numbers(c) for c in row[2:])


def test_screenshots(tmp_path):
    _egl_or_skip()
    stdout, res, out = _run("eval_screenshots", tmp_path)
    shots = res["screenshots"]
    assert "screenshot_viewer_demo" in shots and (not HAS_CT or "screenshot_viewer_ct" in shots)
    for name, d in shots.items():
        img = _png(out / f"{name}.png")
        assert img.shape[:2] == (400, 640)
        assert d["view_object_share"] > 0.05          # the 3D view shows the objects
        panel = img[:, 320:]
        assert len(np.unique(panel.reshape(-1, 3), axis=0)) > 20   # the panel is drawn
