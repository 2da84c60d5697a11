"""`tagcast render`: exit codes, files, options in the label file's own values, --bench JSON."""

import json

import numpy as np
import pytest
from PIL import Image

from tagcast.cli.main import main
from tests.waiting import HANG_S


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("TAGCAST_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "cache"))


@pytest.fixture
def files(tmp_path):
    """A volume and a label file (.npy, 1 mm voxels) with objects 5, 20 and 700."""
    n = 32
    x, y, z = np.mgrid[:n, :n, :n]
    lab = np.zeros((n, n, n), np.int32)
    lab[(x - 10) ** 2 + (y - 16) ** 2 + (z - 16) ** 2 < 36] = 5
    lab[(x - 22) ** 2 + (y - 16) ** 2 + (z - 16) ** 2 < 36] = 20
    lab[14:18, 4:28, 4:8] = 700
    vol = (lab > 0).astype(np.float32) * 100.0
    np.save(tmp_path / "ct.npy", vol)
    np.save(tmp_path / "seg.npy", lab)
    return tmp_path / "ct.npy", tmp_path / "seg.npy"


def png(path):
    return np.asarray(Image.open(path).convert("RGBA"))


def run(args, capsys):
    rc = main(["render", *map(str, args)])
    out, err = capsys.readouterr()
    return rc, out, err


def test_demo_renders_a_png(tmp_path, capsys):
    out = tmp_path / "demo.png"
    rc, _, err = run(["--demo", "--demo-size", "32", "--size", "64x48", "-o", out], capsys)
    assert rc == 0, err
    img = png(out)
    assert img.shape == (48, 64, 4) and img[..., :3].max() > 50
    assert [p.name for p in tmp_path.iterdir()] == ["demo.png"]  # no temp file left behind


def test_never_overwrites_without_force(tmp_path, capsys, files):
    ct, seg = files
    out = tmp_path / "o.png"
    out.write_bytes(b"precious")
    rc, _, err = run([ct, "--labels", seg, "--size", "32x32", "-o", out], capsys)
    assert rc == 2 and "exists" in err and "--force" in err and out.read_bytes() == b"precious"
    rc, _, err = run([ct, "--labels", seg, "--size", "32x32", "-o", out, "--force"], capsys)
    assert rc == 0, err
    assert png(out).shape == (32, 32, 4)


def test_focus_and_object_mode_speak_file_values(tmp_path, capsys, files):
    ct, seg = files
    common = [ct, "--labels", seg, "--size", "64x64", "--shading", "off", "--mode", "nearest"]
    rc, _, err = run(common + ["-o", tmp_path / "all.png"], capsys)
    assert rc == 0, err
    rc, _, err = run(common + ["--focus", "20,700", "-o", tmp_path / "f.png"], capsys)
    assert rc == 0, err
    rc, _, err = run(common + ["--focus", "20,700", "--object-mode", "700=contour",
                               "-o", tmp_path / "m.png"], capsys)
    assert rc == 0, err
    a, f, m = png(tmp_path / "all.png"), png(tmp_path / "f.png"), png(tmp_path / "m.png")
    lit = lambda img: (img[..., :3].max(-1) > 0).sum()  # noqa: E731
    assert lit(f) < lit(a)            # object 5 hidden
    assert not np.array_equal(f, m)   # 700 drawn as a contour now
    rc, _, err = run(common + ["--focus", "6", "-o", tmp_path / "x.png"], capsys)
    assert rc == 2 and "6" in err and not (tmp_path / "x.png").exists()
    rc, _, err = run(common + ["--object-mode", "5=glow", "-o", tmp_path / "x.png"], capsys)
    assert rc == 2 and "object-mode" in err


@pytest.mark.parametrize("args,needle", [
    ([], "IN"),
    (["--demo", "--size", "12"], "WxH"),
    (["--demo", "--background", "red"], "background"),
    (["--demo", "-o", "out.jpg"], ".png"),
    (["--demo", "--step", "0"], "step"),
])
def test_bad_input_is_a_one_line_error(tmp_path, capsys, args, needle):
    args = [a if a != "out.jpg" else tmp_path / a for a in args]
    if "-o" not in args:
        args = args + ["-o", tmp_path / "o.png"]
    rc, _, err = run(args, capsys)
    assert rc == 2 and needle in err
    assert err.startswith("tagcast: error:") and err.count("\n") == 1
    assert not (tmp_path / "o.png").exists()


def test_volume_beyond_the_gl_texture_limit_renders_a_coarser_level_and_says_so(tmp_path, capsys):
    # issue 12: headless render draws the finest pyramid level that fits (GL limits included)
    np.save(tmp_path / "long.npy", np.zeros((2100, 2, 2), np.float32))
    rc, _, err = run([tmp_path / "long.npy", "-o", tmp_path / "o.png"], capsys)
    assert rc == 0 and "GL size limit" in err and "pyramid level 1 (1050×1×1)" in err
    assert (tmp_path / "o.png").exists()


def test_bench_prints_one_json_line(tmp_path, capsys, files):
    ct, seg = files
    rc, out, err = run([ct, "--labels", seg, "--size", "48x48", "--bench", "3", "--mode", "membership"],
                       capsys)
    assert rc == 0, err
    lines = out.strip().splitlines()
    assert len(lines) == 1
    res = json.loads(lines[0])
    for key in ("mode", "size", "frames", "wall_ms_median", "cpu_ms_median", "samples_per_frame",
                "skipped_fraction"):
        assert key in res
    assert res["mode"] == "membership" and res["frames"] == 3 and res["size"] == [48, 48]
    assert res["samples_per_frame"] > 0 and 0 <= res["skipped_fraction"] < 1
    assert res["samples_in_objects_per_frame"] <= res["samples_per_frame"]


def test_real_ct_with_labels_renders_the_liver_on_the_image_left(tmp_path, capsys, totalseg_dir):
    """TotalSegmentator's example CT + labels (liver = 5): anterior view, radiological sides."""
    ct, seg = totalseg_dir / "example_ct_sm.nii.gz", totalseg_dir / "example_seg.nii.gz"
    out = tmp_path / "liver.png"
    rc, _, err = run([ct, "--labels", seg, "--focus", "5", "--shading", "off", "--zoom", "2",
                      "--size", "128x128", "-o", out], capsys)
    assert rc == 0, err
    img = png(out)
    lit = img[..., :3].max(-1) > 0
    cols = np.nonzero(lit)[1]
    assert lit.sum() > 300
    assert cols.mean() < 64  # the patient's right (liver) is on the image left in an anterior view


def test_lut_presets_work_as_in_the_viewer(tmp_path):
    """`--lut figure17` is the paper's Fig. 17 table: label 1 drawn in its RGB (140, 198, 255)."""
    import subprocess
    import sys

    import numpy as np
    from PIL import Image

    from tests.conftest import REPO

    out = tmp_path / "fig17.png"
    res = subprocess.run([sys.executable, "-m", "tagcast", "render", "--demo", "--demo-size", "32",
                          "--lut", "figure17", "--focus", "1", "--shading", "off", "--size", "48x48",
                          "-o", str(out)], cwd=REPO, capture_output=True, text=True, timeout=HANG_S)
    assert res.returncode == 0, res.stderr
    img = np.asarray(Image.open(out).convert("RGB")).reshape(-1, 3).astype(int)
    lit = img[img.sum(1) > 30]
    assert len(lit) > 20
    hue = lit / lit.max(1, keepdims=True)  # translucent light blue: same hue as (140, 198, 255)
    np.testing.assert_allclose(np.median(hue, 0), np.array([140, 198, 255]) / 255, atol=0.08)
