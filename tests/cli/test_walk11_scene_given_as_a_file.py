"""A saved scene given where an image or label file goes names the files it holds.  MR walk
(WALK8, docs/walk-session11.md): after *Save scene* a user ran ``tagcast info mr_walk.tagcast.json``
and got "unrecognised file type; tagcast reads NIfTI …" — a list of formats that says nothing of
the scene tagcast itself wrote, nor of the ``.seg.nrrd`` beside it that every command reads."""

import pytest

from tests.cli.test_scene_cli import _tagcast, scene  # noqa: F401


@pytest.mark.parametrize("command", [["info"], ["stats"], ["render", "-o", "x.png"]])
def test_a_scene_given_as_a_file_names_its_files(scene, command):  # noqa: F811
    tmp_path, path, _, _ = scene
    out = tmp_path / "x.png"
    args = [command[0], str(path), *[str(out) if a == "x.png" else a for a in command[1:]]]
    run = _tagcast(*args)
    assert run.returncode == 2, run.stderr
    line = run.stderr.strip()
    assert len(line.splitlines()) == 1 and "Traceback" not in line, line
    assert "s.tagcast.json: a scene saved by the viewer" in line, line
    assert "tagcast view s.tagcast.json" in line and "s.seg.nrrd" in line, line
    assert "unrecognised file type" not in line, line
    assert not out.exists()


def test_a_scene_whose_manifest_is_unreadable_still_names_its_segmentation(tmp_path):
    path = tmp_path / "broken.tagcast.json"
    path.write_text("{ not json")
    run = _tagcast("info", str(path))
    assert run.returncode == 2, run.stderr
    assert "a scene saved by the viewer" in run.stderr and "broken.seg.nrrd" in run.stderr, run.stderr
