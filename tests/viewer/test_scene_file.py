"""A saved scene (NAME.tagcast.json + NAME.seg.nrrd, tagcast.scene_file) opened back is the
session it was saved from: on the shared real CT, objects grown and accepted, seeds of every
object and background, a LUT with a hidden object and a changed opacity, a turned camera — all
back voxel for voxel and field for field, and the next Grow of a new object gives what the
original session's gives.  Bad scenes are one line in the status line, the open scene untouched;
a failed save leaves no manifest."""

import json
import os

import numpy as np
import pytest
from tagcast.errors import TagcastError
from tagcast.model.state import ViewerState
from tagcast.viewer.actions import keys
from tagcast.viewer.actions import scene_file as scene_actions
from tagcast.viewer.editor import grow_preview, objects
from tagcast.viewer.editor import state as es

from tests.viewer.opening import open_file
from tests.viewer.test_live_regrow_exact import _inside, _stroke, ct  # noqa: F401 (fixture)
from tests.waiting import HANG_S

SPLEEN, LIVER, KIDNEY = 1, 5, 2      # TotalSegmentator's values in example_seg


def _grow(st):
    job = grow_preview.start(st)
    assert job.wait(HANG_S), "grow did not finish"
    assert grow_preview.poll(st), job.error
    return st.labels.original().copy()


@pytest.fixture
def session(ct):
    """Spleen and liver grown from seeds and accepted, background seeds, a LUT and view edited."""
    st, truth = ct
    made = {}
    for name, value in (("spleen", SPLEEN), ("liver", LIVER)):
        made[value] = objects.create_object(st, name)
        for k in (2, 4):
            _stroke(st, made[value], _inside(truth, value, k))
    far = np.argwhere(truth == 0)
    for k in range(5):
        _stroke(st, es.BACKGROUND_SEED, tuple(int(x) for x in far[(2 * k + 1) * len(far) // 10]))
    _grow(st)
    assert grow_preview.accept(st)
    st.lut.update(made[SPLEEN], visible=False)
    e = st.lut.entries[made[LIVER]]
    st.lut.update(made[LIVER], rgba=(*e.rgba[:3], 0.4))
    st.camera.azimuth, st.camera.elevation = 37.0, -12.0
    st.window, st.level = 350.0, 55.0
    return st, truth, made


def _reopen(path):
    st = ViewerState()
    open_file(st, path)
    return st


def test_a_scene_opens_back_as_it_was_saved(session, tmp_path):
    st, _, made = session
    assert st.history.unsaved
    written = scene_actions.save_scene(st, str(tmp_path / "abdomen"))
    assert written == str(tmp_path / "abdomen.tagcast.json")
    assert (tmp_path / "abdomen.seg.nrrd").is_file()
    assert not st.history.unsaved                  # the close prompt no longer asks
    info = json.loads((tmp_path / "abdomen.tagcast.json").read_text())
    assert info["format"] == "tagcast-scene" and info["version"] == 1
    assert os.path.isabs(info["image_absolute"]) and not os.path.isabs(info["image"])
    assert info["focus"] == [made[LIVER]]

    back = _reopen(tmp_path / "abdomen.tagcast.json")
    assert back.volume.path == st.volume.path or os.path.samefile(back.volume.path, st.volume.path)
    np.testing.assert_array_equal(back.labels.original(), st.labels.original())
    np.testing.assert_array_equal(es.editor(back).seeds, es.editor(st).seeds)
    assert np.count_nonzero(es.editor(back).seeds == es.BACKGROUND_SEED) > 0
    for v in (made[SPLEEN], made[LIVER]):
        a, b = st.lut.entries[v], back.lut.entries[v]
        assert (a.name, a.visible, a.mode) == (b.name, b.visible, b.mode)
        np.testing.assert_allclose(a.rgba, b.rgba, atol=1e-6)
    assert not back.lut.entries[made[SPLEEN]].visible
    assert (back.camera.azimuth, back.camera.elevation) == (37.0, -12.0)
    assert (back.window, back.level) == (350.0, 55.0)
    assert back.settings == st.settings
    assert not back.history.unsaved
    assert back.status.startswith("opened scene abdomen.tagcast.json: 2 objects")


def test_a_grow_after_reopening_equals_the_grow_of_the_original_session(session, tmp_path):
    st, truth, made = session
    scene_actions.save_scene(st, str(tmp_path / "s.tagcast.json"))
    back = _reopen(tmp_path / "s.tagcast.json")
    results = []
    for state in (st, back):
        new = objects.create_object(state, "kidney")
        for k in (2, 4):
            _stroke(state, new, _inside(truth, KIDNEY, k))
        results.append((new, _grow(state)))
    (new_a, grown_a), (new_b, grown_b) = results
    assert new_a == new_b
    np.testing.assert_array_equal(grown_a, grown_b)
    # it competed with the accepted objects: they are kept as accepted
    for v in (made[SPLEEN], made[LIVER]):
        assert np.count_nonzero(grown_b == v) == np.count_nonzero(st.labels.original() == v) > 0


def test_ctrl_s_saves_the_scene_again_and_another_volume_is_not_saved_over_it(session, tmp_path):
    st, _, made = session
    assert keys.key(st, "s", ctrl=True)
    assert "type one in the File tab" in st.status and not (tmp_path / "x.tagcast.json").exists()
    scene_actions.save_scene(st, str(tmp_path / "x.tagcast.json"))
    st.lut.update(made[LIVER], name="hepar")
    assert keys.key(st, "s", ctrl=True)
    assert st.status.startswith("saved scene x.tagcast.json"), st.status
    assert _reopen(tmp_path / "x.tagcast.json").lut.entries[made[LIVER]].name == "hepar"
    from dataclasses import replace

    from tagcast.viewer.actions import scene

    written = (tmp_path / "x.tagcast.json").read_bytes()
    scene.load_scene(st, replace(st.volume, path=str(tmp_path / "other.nii.gz")))
    assert keys.key(st, "s", ctrl=True)            # another volume: not saved over the scene
    assert "type one in the File tab" in st.status
    assert (tmp_path / "x.tagcast.json").read_bytes() == written


def test_an_existing_scene_is_replaced_only_with_overwrite(session, tmp_path):
    st, _, _ = session
    scene_actions.save_scene(st, str(tmp_path / "a.tagcast.json"))
    with pytest.raises(TagcastError, match="already exists"):
        scene_actions.save_scene(st, str(tmp_path / "a.tagcast.json"))
    scene_actions.save_scene(st, str(tmp_path / "a.tagcast.json"), force=True)


def test_a_failed_save_leaves_no_manifest(session, tmp_path, monkeypatch):
    import tagcast.io

    st, _, _ = session

    def full_disk(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(tagcast.io, "write_labels", full_disk)
    with pytest.raises(OSError):
        scene_actions.save_scene(st, str(tmp_path / "b.tagcast.json"))
    assert st.history.unsaved                      # still unsaved: the close prompt still asks
    assert sorted(os.listdir(tmp_path)) == []      # no manifest, no temporaries


def test_a_failed_manifest_write_leaves_no_manifest(session, tmp_path, monkeypatch):
    import tagcast.scene_file as sf

    st, _, _ = session
    monkeypatch.setattr(sf.json, "dumps", lambda *a, **k: (_ for _ in ()).throw(OSError("boom")))
    with pytest.raises(OSError):
        scene_actions.save_scene(st, str(tmp_path / "c.tagcast.json"))
    assert not (tmp_path / "c.tagcast.json").exists()


def _bad(tmp_path, session, edit):
    st, _, _ = session
    scene_actions.save_scene(st, str(tmp_path / "d.tagcast.json"), force=True)
    path = tmp_path / "d.tagcast.json"
    edit(path)
    before = (st.volume, st.labels, st.labels_revision)
    with pytest.raises(TagcastError) as err:
        open_file(st, path)
    assert (st.volume, st.labels, st.labels_revision) == before     # the open scene untouched
    assert "\n" not in str(err.value) and str(path) in str(err.value)
    return str(err.value)


def test_bad_scenes_are_one_line_in_the_status_and_leave_the_scene(session, tmp_path):
    msg = _bad(tmp_path, session, lambda p: p.write_text("{not json"))
    assert "not JSON" in msg
    msg = _bad(tmp_path, session, lambda p: p.write_text(
        json.dumps({**json.loads(p.read_text()), "version": 7})))
    assert "version 7" in msg and "update tagcast" in msg

    def moved(p):
        info = json.loads(p.read_text())
        p.write_text(json.dumps({**info, "image": "gone/ct.nii.gz", "image_absolute": "/nope/ct.nii.gz"}))
    msg = _bad(tmp_path, session, moved)
    assert "image gone/ct.nii.gz is not found" in msg

    def other_grid(p):
        info = json.loads(p.read_text())
        info["grid"]["shape"] = [9, 9, 9]
        p.write_text(json.dumps(info))
    msg = _bad(tmp_path, session, other_grid)
    assert "saved on 9×9×9" in msg


def test_the_close_prompt_saves_the_open_scene(session, tmp_path):
    from tagcast.viewer.close_prompt import NothingLost

    st, _, made = session
    scene_actions.save_scene(st, str(tmp_path / "p.tagcast.json"))
    back = _reopen(tmp_path / "p.tagcast.json")
    from tagcast.viewer.actions import lut

    lut.rename(back, made[LIVER], "hepar")         # an edit not saved yet
    prompt = NothingLost()
    assert not prompt.may_close(back)
    assert prompt.path == str(tmp_path / "p.tagcast.json")     # Save proposes the open scene
    assert prompt.save(back, prompt.path), prompt.message
    assert _reopen(tmp_path / "p.tagcast.json").lut.entries[made[LIVER]].name == "hepar"
