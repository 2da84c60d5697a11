"""Issue 13 on the command line: ``tagcast info --lut`` names the labels, ``--frame-focus``
aims the camera at the focused objects (names accepted as in ``--focus``)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tagcast.cli.main import main


@pytest.fixture
def two_kidneys(tmp_path):
    """A label file with two small 'kidneys' in a corner of a 64³ grid, a CT-like volume, a LUT."""
    from tagcast import io
    from tagcast.model.labels import labels_from_array

    lab = np.zeros((64, 64, 64), np.uint8)
    lab[4:10, 4:12, 4:14] = 2
    lab[14:20, 4:12, 4:14] = 3
    lab[40:60, 30:60, 30:60] = 9     # a big object elsewhere
    aff = np.eye(4)
    io.write_labels(labels_from_array(lab, affine=aff, spacing=(1, 1, 1)), tmp_path / "seg.nii.gz")
    data = (lab * 30).astype(np.int16)
    import nibabel as nib

    nib.save(nib.Nifti1Image(data, aff), str(tmp_path / "ct.nii.gz"))
    lut = {"format": "tagcast-lut", "version": 1, "objects": [
        {"label": 2, "name": "kidney_right", "rgba": [1, 0, 0, 1]},
        {"label": 3, "name": "kidney_left", "rgba": [0, 1, 0, 1]},
        {"label": 9, "name": "liver", "rgba": [0, 0, 1, 1]}]}
    (tmp_path / "names.json").write_text(json.dumps(lut))
    return tmp_path


def test_info_lut_prints_the_names(two_kidneys, capsys):
    assert main(["info", str(two_kidneys / "seg.nii.gz"), "--lut", str(two_kidneys / "names.json")]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line.split()[-1] for line in out.splitlines() if line.strip()[:1].isdigit()}
    assert rows == {"2": "kidney_right", "3": "kidney_left", "9": "liver"}
    assert main(["info", str(two_kidneys / "seg.nii.gz"), "--lut", str(two_kidneys / "names.json"),
                 "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["label_names"] == {"2": "kidney_right", "3": "kidney_left", "9": "liver"}


def test_info_lut_on_an_intensity_volume_is_a_clear_error(two_kidneys, capsys):
    assert main(["info", str(two_kidneys / "ct.nii.gz"), "--lut", "totalseg"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tagcast: error:") and "--labels" in err and "Traceback" not in err


def _render(tmp_path, *extra):
    from tests.cli.test_render_cli import png

    out = tmp_path / f"r{len(list(tmp_path.glob('r*.png')))}.png"
    assert main(["render", str(tmp_path / "ct.nii.gz"), "--labels", str(tmp_path / "seg.nii.gz"),
                 "--lut", str(tmp_path / "names.json"), "--size", "96x96", "--shading", "off",
                 "-o", str(out), *extra]) == 0
    return png(out)


def _extent(img, channel):
    m = (img[..., channel] > 60) & (img[..., [c for c in range(3) if c != channel]].max(-1) < 60)
    rows, cols = np.nonzero(m)
    return (rows.max() - rows.min() + 1, cols.max() - cols.min() + 1) if len(rows) else (0, 0)


def test_frame_focus_fills_the_view_with_the_named_objects(two_kidneys):
    plain = _render(two_kidneys, "--focus", "kidney_left,kidney_right")
    framed = _render(two_kidneys, "--focus", "kidney_left,kidney_right", "--frame-focus")
    # the small kidneys in a corner become several times larger and sit in the middle
    assert _extent(framed, 0)[0] > 2.5 * _extent(plain, 0)[0] > 0
    both = (framed[..., :3].max(-1) > 60)
    rows, cols = np.nonzero(both)
    assert abs(rows.mean() - 48) < 12 and abs(cols.mean() - 48) < 12
    assert _extent(framed, 2) == (0, 0)              # the liver stays hidden


def test_frame_focus_without_focus_is_a_clear_error(two_kidneys, capsys):
    code = main(["render", str(two_kidneys / "ct.nii.gz"), "--labels", str(two_kidneys / "seg.nii.gz"),
                 "--frame-focus", "-o", str(two_kidneys / "x.png")])
    assert code == 2
    assert "--focus" in capsys.readouterr().err
    assert not (two_kidneys / "x.png").exists()


def test_object_mode_takes_a_name(two_kidneys):
    dvr = _render(two_kidneys, "--focus", "kidney_left,kidney_right", "--frame-focus")
    contour = _render(two_kidneys, "--focus", "kidney_left,kidney_right", "--frame-focus",
                      "--object-mode", "kidney_left=contour")
    green = lambda img: (img[..., 1] > 200).sum()   # noqa: E731 - kidney_left is green
    assert green(contour) < 0.7 * green(dvr)        # the face-on middle of a contour is faint
    assert np.array_equal(dvr[..., 0] > 200, contour[..., 0] > 200)   # kidney_right unchanged


def test_view_starts_with_the_focus_framed(two_kidneys, tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    monkeypatch.setattr("tagcast.viewer.window.has_display", lambda: False)
    shots = {}
    for name, extra in (("all", []), ("kidneys", ["--focus", "kidney_left,kidney_right", "--frame-focus"])):
        out = tmp_path / f"{name}.png"
        assert main(["view", str(two_kidneys / "ct.nii.gz"), "--labels", str(two_kidneys / "seg.nii.gz"),
                     "--lut", str(two_kidneys / "names.json"), "--size", "640x480", "--no-panel",
                     "--frames", "2", "--screenshot", str(out), *extra]) == 0
        from tests.cli.test_render_cli import png

        shots[name] = png(out)[:320]                       # the 3D view (the slices are below)
    blue = lambda img: ((img[..., 2] > 150) & (img[..., 0] < 80)).mean()   # noqa: E731 - the liver
    red = lambda img: ((img[..., 0] > 150) & (img[..., 1] < 80)).mean()    # noqa: E731
    assert blue(shots["all"]) > 0.01 and blue(shots["kidneys"]) == 0
    assert red(shots["kidneys"]) > 3 * red(shots["all"]) > 0


def test_view_frame_focus_without_focus_is_a_clear_error(two_kidneys, capsys):
    assert main(["view", str(two_kidneys / "ct.nii.gz"), "--frame-focus", "--frames", "1"]) == 2
    assert "--focus" in capsys.readouterr().err
