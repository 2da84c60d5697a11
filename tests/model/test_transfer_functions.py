"""Transfer functions by name or file: presets, JSON files, and clean errors for bad files."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from tagcast.errors import TagcastError
from tagcast.model import transfer_functions as T
from tagcast.model.volume import Volume
from tests.waiting import HANG_S


def _vol(lo=-1000.0, hi=1000.0):
    data = np.linspace(lo, hi, 8 * 8 * 8, dtype=np.float32).reshape(8, 8, 8)
    return Volume(data=data, spacing=(1.0, 1.0, 1.0), affine=np.eye(4))


def test_presets_by_name_in_any_spelling():
    assert T.tf_preset("bone") == T.tf_preset("BONE")
    assert T.tf_preset("soft-tissue") == T.tf_preset("soft_tissue") == T.tf_preset("soft tissue")
    grey = T.tf_preset("grey", _vol(-500, 1500))
    assert grey[0][0] == -500 and grey[-1][0] == 1500       # stretched over the volume's values
    with pytest.raises(TagcastError, match="give the volume"):
        T.tf_preset("grey")
    with pytest.raises(TagcastError, match="unknown transfer function 'purple'"):
        T.tf_arg("purple")


def test_a_saved_file_loads_back_the_same_points(tmp_path):
    pts = T.tf_preset("lung")
    path = T.save_tf_file(pts, tmp_path / "lung.json")
    assert json.loads(path.read_text())["points"][2] == list(pts[2])
    assert T.tf_arg(str(path)) == pts
    with pytest.raises(TagcastError, match="exists"):
        T.save_tf_file(pts, path)


@pytest.mark.parametrize("text,why", [
    ("not json", "not a readable JSON"),
    ('{"pts": []}', "expected"),
    ('{"points": [[0, 1, 1]]}', "value, r, g, b, a"),
    ('{"points": [[0, 1, 1, 1, 2]]}', "in \\[0, 1\\]"),
    ('{"points": [[10, 0, 0, 0, 0], [5, 1, 1, 1, 1]]}', "increasing"),
    ('{"points": [[NaN, 0, 0, 0, 0]]}', "finite"),
])
def test_malformed_files_are_one_line_errors_naming_the_file(tmp_path, text, why):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(TagcastError, match=why) as err:
        T.load_tf_file(path)
    assert "bad.json" in str(err.value) and "\n" not in str(err.value)


def test_render_tf_on_the_command_line(gl_ctx, tmp_path):
    def render(*extra):
        out = tmp_path / f"r{len(list(tmp_path.iterdir()))}.png"
        res = subprocess.run([sys.executable, "-m", "tagcast", "render", "--demo", "--demo-size", "32",
                              "--mode", "baseline", "--size", "64x64", *extra, "-o", str(out)],
                             capture_output=True, text=True, timeout=HANG_S)
        return res, out

    res_bone, bone = render("--tf", "bone")
    res_lung, lung = render("--tf", "lung")
    assert res_bone.returncode == 0 and res_lung.returncode == 0, res_bone.stderr + res_lung.stderr
    assert bone.read_bytes() != lung.read_bytes()
    T.save_tf_file(T.tf_preset("bone"), tmp_path / "bone.json")
    res_file, from_file = render("--tf", str(tmp_path / "bone.json"))
    assert res_file.returncode == 0 and from_file.read_bytes() == bone.read_bytes()
    (tmp_path / "broken.json").write_text('{"points": 3}')
    res, out = render("--tf", str(tmp_path / "broken.json"))
    assert res.returncode == 2 and not out.exists()
    assert res.stderr.startswith("tagcast: error: ") and "broken.json" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    res, _ = render("--tf", "purple")
    assert res.returncode == 2 and "grey, ct, bone, soft-tissue, lung" in res.stderr
