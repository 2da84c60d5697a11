"""The close prompt proposes the file the labels were last saved to: after a save to another name
in the same session it still proposed ``<ct>-labels.seg.nrrd`` beside the volume (a second copy
under a name the user never chose).  A scene saved after the labels is the newer save, and
proposed instead; Save in the prompt saves over the proposed file without the overwrite tick,
as it does for the open scene."""

import dataclasses
import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

from tagcast.io import load_labels
from tagcast.viewer.actions import files
from tagcast.viewer.actions import scene_file as scene_actions
from tagcast.viewer.close_prompt import NothingLost, default_save_path

from tests.viewer.test_nothing_lost import _paint, _state


def _on_disk(tmp_path):
    st = _state()
    st.volume = dataclasses.replace(st.volume, path=str(tmp_path / "ct.nii.gz"))
    return st


def test_the_prompt_proposes_the_file_last_saved_to_and_saves_over_it(tmp_path):
    st = _on_disk(tmp_path)
    _paint(st, 7, (10, 10, 10))
    mine = tmp_path / "liver-draft.seg.nrrd"
    files.save_labels_file(st, str(mine))
    _paint(st, 7, (12, 12, 12))                   # more work after the save
    guard = NothingLost()
    assert not guard.may_close(st)
    assert guard.path == str(mine)                # was .../ct-labels.seg.nrrd
    assert guard.save(st, guard.path)             # no overwrite tick needed: it is the same file
    back = load_labels(str(mine), like=st.volume)
    assert (back.original()[12, 12, 12] == 7)
    assert not (tmp_path / "ct-labels.seg.nrrd").exists()


def test_a_scene_saved_after_the_labels_is_proposed_and_labels_after_a_scene(tmp_path):
    st = _on_disk(tmp_path)
    _paint(st)
    files.save_labels_file(st, str(tmp_path / "a.seg.nrrd"))
    scene = scene_actions.save_scene(st, str(tmp_path / "study.tagcast.json"))
    assert default_save_path(st) == scene
    files.save_labels_file(st, str(tmp_path / "b.nii.gz"))
    assert default_save_path(st) == str(tmp_path / "b.nii.gz")


def test_another_volume_forgets_the_last_file(tmp_path):
    st = _on_disk(tmp_path)
    _paint(st)
    files.save_labels_file(st, str(tmp_path / "a.seg.nrrd"))
    st.volume = dataclasses.replace(st.volume, path=str(tmp_path / "mr.nii.gz"))
    assert default_save_path(st) == str(tmp_path / "mr-labels.seg.nrrd")


def test_the_prompts_field_shows_the_last_file(gl_ctx, tmp_path, monkeypatch):
    from tagcast.viewer.headless_ui import HeadlessUI

    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    st = _on_disk(tmp_path)
    _paint(st)
    files.save_labels_file(st, str(tmp_path / "mine.seg.nrrd"))
    _paint(st, 7, (14, 14, 14))
    with HeadlessUI(st, (900, 600), ctx=gl_ctx) as ui:
        ui.frame()
        st.quit_requested = True
        assert ui.step()                          # the prompt is up, not closed
        ui.frame()
        assert "unsaved:path" in ui.frame_ui.panel.rects
        assert ui.nothing_lost.path == str(tmp_path / "mine.seg.nrrd")


def test_another_volume_with_no_file_forgets_the_last_file_even_where_its_id_is_reused(
        tmp_path, monkeypatch):
    # A volume with no file of its own (the demo, a generated scan) was recognised by id(): a
    # later volume given the freed one's id was proposed the old volume's labels file to save
    # over.  id() made to collide here, as a reuse looks.
    monkeypatch.setattr(files, "id", lambda obj: 1, raising=False)
    st = _state()
    assert not getattr(st.volume, "path", None)
    _paint(st)
    mine = tmp_path / "demo.seg.nrrd"
    files.save_labels_file(st, str(mine))
    assert files.last_labels_file(st) == str(mine)
    st.volume = dataclasses.replace(st.volume, data=st.volume.data + 1)
    assert files.last_labels_file(st) is None
