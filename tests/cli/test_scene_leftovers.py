"""What a killed scene save leaves is settled the next time the scene is opened or saved
(note5: "a pending file left by a killed save stays until the next save"): the pending
segmentation and the temporary a dead writer left are removed on opening (and said), a save
over a scene whose last rename did not happen finishes it first instead of overwriting the only
copy of that scene's segmentation."""

from __future__ import annotations

import os
import shutil

import pytest

from tests.cli.test_scene_pair import NEW, OLD, _fail_at, _files, _save_new, _which, saved  # noqa: F401


def _killed_states(folder, vol, monkeypatch, tmp_path_factory):
    """{rename's target: copy of the folder just before that rename} of one save of NEW."""
    real_replace, states = os.replace, {}

    dead = _dead_pid()

    def replace(src, dst, *a, **k):
        snap = tmp_path_factory.mktemp("killed")
        for n in _files(folder):      # as a process killed here leaves them: its pid is gone
            if n.startswith(".tagcast-claim-"):
                (snap / n).write_text(str(dead))
            elif n.startswith(f".tagcast-p{os.getpid()}-"):
                shutil.copy2(folder / n, snap / n.replace(f"-p{os.getpid()}-", f"-p{dead}-"))
            else:
                shutil.copy2(folder / n, snap / n)
        (snap / "img").symlink_to(folder / "img")
        states[os.path.basename(dst)] = snap
        return real_replace(src, dst, *a, **k)

    with monkeypatch.context() as m:
        m.setattr(os, "replace", replace)
        _save_new(folder, vol)
    return states


def _dead_pid():
    from tagcast.output_claim import process_alive

    return next(p for p in range(4_000_000, 4_100_000) if not process_alive(p))


def test_opening_removes_the_pending_file_a_killed_save_left(saved, monkeypatch, tmp_path_factory):
    from tagcast.scene_file import open_scene_file

    folder, vol = saved
    snap = _killed_states(folder, vol, monkeypatch, tmp_path_factory)["s.tagcast.json"]
    assert ".s.pending.seg.nrrd" in _files(snap)            # killed before the manifest's rename
    temp, = [n for n in _files(snap) if n.startswith(".tagcast-p")]     # the manifest's text
    _, scene = open_scene_file(snap / "s.tagcast.json")
    assert _files(snap) == ["s.seg.nrrd", "s.tagcast.json"] and _which(snap, vol) == OLD
    assert scene.removed_leftover == (".s.pending.seg.nrrd", temp)       # (said in the viewer)


def test_opening_removes_the_temporary_of_a_dead_writer(saved, monkeypatch, tmp_path_factory):
    from tagcast.scene_file import open_scene_file

    folder, vol = saved
    snap = _killed_states(folder, vol, monkeypatch, tmp_path_factory)[".s.pending.seg.nrrd"]
    temp, = [n for n in _files(snap) if n.startswith(".tagcast-p")]     # the dead writer's
    _, scene = open_scene_file(snap / "s.tagcast.json")
    assert _files(snap) == ["s.seg.nrrd", "s.tagcast.json"] and _which(snap, vol) == OLD
    assert scene.removed_leftover == (temp,)


def test_the_manifests_own_pending_file_is_kept_and_finished(saved, monkeypatch, tmp_path_factory):
    from tagcast.scene_file import open_scene_file

    folder, vol = saved
    snap = _killed_states(folder, vol, monkeypatch, tmp_path_factory)["s.seg.nrrd"]
    _, scene = open_scene_file(snap / "s.tagcast.json")      # killed before the last rename
    assert _which(snap, vol) == NEW and _files(snap) == ["s.seg.nrrd", "s.tagcast.json"]
    assert scene.removed_leftover == ()


def test_a_save_over_an_unfinished_one_finishes_it_first(saved, monkeypatch, tmp_path_factory):
    """The manifest names the pending file (the last rename did not happen); a new save wrote
    its segmentation over that pending file, so when it failed the scene's segmentation was
    gone ('not the one this manifest was saved with')."""
    from tagcast.scene_file import write_scene

    from tests.cli.test_scene_pair import _scene_parts

    folder, vol = saved
    snap = _killed_states(folder, vol, monkeypatch, tmp_path_factory)["s.seg.nrrd"]
    labels, lut, seeds, _ = _scene_parts(OLD, vol)
    with monkeypatch.context() as m:
        _fail_at(m, "manifest text")
        with pytest.raises(Exception, match="No space left"):
            write_scene(snap / "s.tagcast.json", volume=vol, labels=labels, lut=lut,
                        seeds=seeds, force=True)
    assert _which(snap, vol) == NEW and _files(snap) == ["s.seg.nrrd", "s.tagcast.json"]


def test_a_save_removes_a_killed_saves_pending_file(saved, monkeypatch, tmp_path_factory):
    from tagcast.scene_file import write_scene

    folder, vol = saved
    snap = _killed_states(folder, vol, monkeypatch, tmp_path_factory)["s.tagcast.json"]
    write_scene(snap / "s.tagcast.json", volume=vol, force=True)          # a scene without labels
    assert ".s.pending.seg.nrrd" not in _files(snap)
